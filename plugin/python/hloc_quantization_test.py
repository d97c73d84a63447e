"""cgmatch's quantization against hloc's own: the same raw matches through hloc's
`match_dense.match_and_assign` (from ../shared/vendor/hloc, its network replaced by the raw
matches as match_dense writes them) and through `cgmatch.import_matches` + `export_hloc`
must give bit-identical keypoints, keypoint scores, matches0 and float16 match scores, for
every preset, on real pairs and on adversarial synthetic sets.

Ties are broken as NumPy's argsort and SciPy's KDTree break them; the versions this test ran
with are printed when it fails.
"""
import os
import sys
from pathlib import Path

import cv2
import h5py
import numpy as np
import pytest
import scipy

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cgmatch_hloc_test as stand_ins  # noqa: E402,F401  (pycolmap / extract_features stand-ins)
from hloc import match_dense  # noqa: E402
from hloc.utils.parsers import names_to_pair  # noqa: E402

import cgmatch  # noqa: E402

SHARED = Path(os.environ.get("CGMATCH_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
VERSIONS = f"NumPy {np.__version__}, SciPy {scipy.__version__}"

PRESETS = {  # hloc's confs and cgmatch's default: (cell_size, max_error).
    "cgmatch": (8, 4),
    "loftr": (1, 1),
    "loftr_aachen": (8, 2),
    "loftr_superpoint": (4, 4),
}


def hloc_quantize(tmp, sizes, raw, cell_size, max_error, max_kps):
    """hloc's match_and_assign on `raw` {(name0, name1): (k0, k1, scores)}."""
    tmp.mkdir(parents=True, exist_ok=True)
    pairs_path = tmp / "pairs.txt"
    pairs_path.write_text("".join(f"{a} {b}\n" for a, b in raw))
    match_path, feature_path = tmp / "matches.h5", tmp / "features.h5"

    def write_raw(conf, pairs, image_dir, path, existing_refs=()):
        with h5py.File(str(path), "a") as fd:
            for a, b in pairs:
                k0, k1, s = raw[(a, b)]
                grp = fd.create_group(names_to_pair(a, b))
                grp.create_dataset("keypoints0", data=k0)
                grp.create_dataset("keypoints1", data=k1)
                grp.create_dataset("scores", data=s)

    real = match_dense.match_dense
    match_dense.match_dense = write_raw
    try:
        conf = {"max_error": max_error, "cell_size": cell_size}
        match_dense.match_and_assign(conf, pairs_path, tmp, match_path, feature_path, [], max_kps=max_kps)
    finally:
        match_dense.match_dense = real
    return read_outputs(feature_path, match_path, sizes, raw)


def cgmatch_quantize(tmp, sizes, raw, preset, max_kps):
    tmp.mkdir(parents=True, exist_ok=True)
    images = tmp / "images"
    images.mkdir(exist_ok=True)
    for name, (w, h) in sizes.items():
        cv2.imwrite(str(images / name), np.zeros((h, w), np.uint8))
    cgmatch.import_matches(str(tmp / "db.db"), raw, image_path=str(images), preset=preset,
                           max_keypoints=max_kps or 0)
    cgmatch.export_hloc(str(tmp / "db.db"), str(tmp / "out"))
    return read_outputs(tmp / "out" / "features.h5", tmp / "out" / "matches.h5", sizes, raw)


def read_outputs(feature_path, match_path, sizes, raw):
    out = {}
    with h5py.File(feature_path, "r") as fd:
        for name in sizes:
            kp = fd[name]["keypoints"][()].reshape(-1, 2)  # hloc writes (0,) for no keypoints.
            out[name] = (kp.astype(np.float32), fd[name]["score"][()])
    with h5py.File(match_path, "r") as fd:
        for a, b in raw:
            grp = fd[names_to_pair(a, b)]
            out[(a, b)] = (grp["matches0"][()], grp["matching_scores0"][()])
    return out


def assert_identical(theirs, ours, label):
    for key, (t0, t1) in theirs.items():
        o0, o1 = ours[key]
        where = f"{label}, {key} ({VERSIONS})"
        assert t0.dtype == o0.dtype and t1.dtype == o1.dtype, f"{where}: dtypes {t0.dtype}/{t1.dtype} vs {o0.dtype}/{o1.dtype}"
        assert t0.shape == o0.shape, f"{where}: shape {t0.shape} vs {o0.shape}"
        differ = np.flatnonzero((t0 != o0).reshape(len(t0), -1).any(axis=1)) if t0.size else []
        assert len(differ) == 0, f"{where}: {len(differ)} of {len(t0)} rows differ, first {differ[:5]}"
        assert np.array_equal(t1.view(np.uint8), o1.view(np.uint8)), f"{where}: scores differ"


def compare(tmp_path, label, sizes, raw, presets=PRESETS, max_kps_values=(8192,)):
    for preset, (cell, err) in presets.items():
        for max_kps in max_kps_values:
            case = f"{label}-{preset}-{max_kps}"
            theirs = hloc_quantize(tmp_path / case / "hloc", sizes, raw, cell, err, max_kps)
            ours = cgmatch_quantize(tmp_path / case / "cgmatch", sizes, raw, preset, max_kps)
            assert_identical(theirs, ours, case)


def random_pairs(rng, sizes, pairs, n, snap=None, score_levels=None):
    raw = {}
    for a, b in pairs:
        ends = []
        for name in (a, b):
            w, h = sizes[name]
            p = np.stack([rng.uniform(-0.5, w - 0.5, n), rng.uniform(-0.5, h - 0.5, n)], 1)
            if snap is not None:
                p = snap(p, w, h)
            ends.append(p.astype(np.float32))
        if score_levels:
            scores = rng.choice(score_levels, n).astype(np.float32)
        else:
            scores = rng.uniform(0, 1, n).astype(np.float32)
        raw[(a, b)] = (ends[0], ends[1], scores)
    return raw


SIZES = {"a.png": (320, 240), "b.png": (300, 260), "c.png": (320, 240), "d.png": (256, 256)}
PAIRS = [("a.png", "b.png"), ("b.png", "c.png"), ("a.png", "c.png"), ("d.png", "a.png"), ("c.png", "d.png")]


def test_random_matches(tmp_path):
    rng = np.random.default_rng(1)
    compare(tmp_path, "random", SIZES, random_pairs(rng, SIZES, PAIRS, 1500), max_kps_values=(8192, 150, 0))


def test_points_on_cell_borders_bin_borders_and_at_max_error(tmp_path):
    """Coordinates on hloc's cell and bin borders (x + 0.5 an odd multiple of half the
    spacing), exactly max_error from a lattice point, and on the half-pixel grid."""
    rng = np.random.default_rng(2)

    def snap(p, w, h):
        kind = rng.integers(0, 4, len(p))
        spacing = rng.choice([1, 2, 4, 8], (len(p), 1))
        border = (np.round((p + 0.5) / spacing - 0.5) + 0.5) * spacing - 0.5
        at_error = np.round((p + 0.5) / spacing) * spacing - 0.5 + rng.choice([-4, -2, -1, 1, 2, 4], p.shape)
        half = np.round(p * 2) / 2
        out = np.where(kind[:, None] == 0, border, np.where(kind[:, None] == 1, at_error, np.where(kind[:, None] == 2, half, p)))
        return np.clip(out, -0.5, np.array([w - 0.5, h - 0.5]))

    raw = random_pairs(rng, SIZES, PAIRS, 1200, snap=snap, score_levels=[0.25, 0.5, 0.75, 1.0])
    compare(tmp_path, "borders", SIZES, raw, max_kps_values=(8192, 60))


def test_crowded_cells_duplicates_ties_and_one_point_matched_twice(tmp_path):
    rng = np.random.default_rng(3)
    raw = {}
    for a, b in PAIRS:
        # Most matches crowd a few cells; exact duplicates; one image0 point to two targets.
        k0 = np.concatenate([rng.uniform(100, 116, (400, 2)), rng.uniform(0, 200, (300, 2))])
        k1 = np.concatenate([rng.uniform(50, 60, (400, 2)), rng.uniform(0, 200, (300, 2))])
        k0 = np.concatenate([k0, k0[:100], k0[100:150]])
        k1 = np.concatenate([k1, k1[:100], rng.uniform(0, 200, (50, 2))])
        s = np.ones(len(k0)) if a == "a.png" else rng.choice([0.5, 1.0], len(k0))
        raw[(a, b)] = (k0.astype(np.float32), k1.astype(np.float32), s.astype(np.float32))
    compare(tmp_path, "crowded", SIZES, raw, max_kps_values=(8192, 25))


def test_pairs_without_matches_and_images_over_the_cap(tmp_path):
    rng = np.random.default_rng(4)
    raw = random_pairs(rng, SIZES, PAIRS, 2000)
    empty = np.zeros((0, 2), np.float32)
    raw[("a.png", "b.png")] = (empty, empty, np.zeros(0, np.float32))
    compare(tmp_path, "empty", SIZES, raw, presets={"cgmatch": (8, 4), "loftr": (1, 1)}, max_kps_values=(8192, 40))


def network_matches(sizes, pairs, paths, resize_max):
    matcher = cgmatch.Matcher(resize_max=resize_max)
    raw = {}
    for a, b in pairs:
        img = [cv2.imread(str(paths[n]), cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255.0 for n in (a, b)]
        pred = matcher.match(img[0], img[1])
        raw[(a, b)] = (pred["keypoints0"], pred["keypoints1"], pred["scores"])
    return raw


@pytest.mark.parametrize("scene,names,resize_max", [
    ("multiview/middlebury_templeSparseRing", None, 640),
    ("homography/oxford_graf", None, 640),
])
def test_real_pairs(tmp_path, scene, names, resize_max):
    folder = SHARED / scene
    if not folder.exists():
        pytest.fail(f"{folder} is missing (set CGMATCH_SHARED_DATA)", pytrace=False)
    files = sorted(p for p in folder.rglob("*") if p.suffix.lower() in (".png", ".jpg", ".ppm", ".pgm"))[:4]
    paths = {p.name: p for p in files}
    sizes = {}
    for name, p in paths.items():
        h, w = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE).shape
        sizes[name] = (w, h)
    names = list(paths)
    pairs = [(names[0], names[1]), (names[1], names[2]), (names[0], names[2]), (names[3], names[1])]
    raw = network_matches(sizes, pairs, paths, resize_max)
    assert all(len(v[2]) > 100 for v in raw.values())
    compare(tmp_path, Path(scene).name, sizes, raw, max_kps_values=(8192, 500))


def test_hlocs_own_files_import_back_as_they_are(tmp_path):
    """hloc's features.h5 / matches.h5 into a database with `import-matches --hloc_*`: an
    image hloc leaves without keypoints (shape (0,)) imports with none; a pair missing from
    matches.h5 is an error that keeps what was committed."""
    import sqlite3
    import subprocess

    sizes = {**SIZES, "e.png": (64, 48)}
    rng = np.random.default_rng(5)
    raw = random_pairs(rng, SIZES, PAIRS, 500)
    empty = np.zeros((0, 2), np.float32)
    raw[("e.png", "a.png")] = (empty, empty, np.zeros(0, np.float32))
    hloc_quantize(tmp_path / "hloc", sizes, raw, 8, 4, 8192)
    with h5py.File(tmp_path / "hloc" / "features.h5", "r") as fd:
        assert fd["e.png"]["keypoints"].shape == (0,)  # What this test is about.
    images = tmp_path / "images"
    images.mkdir()
    for name, (w, h) in sizes.items():
        cv2.imwrite(str(images / name), np.zeros((h, w), np.uint8))

    def run(pairs_text, db):
        (tmp_path / "pairs.txt").write_text(pairs_text)
        return subprocess.run([os.environ["CGMATCH_BIN"], "import-matches", "--database_path", str(db), "--image_path",
                               str(images), "--hloc_features", str(tmp_path / "hloc" / "features.h5"),
                               "--hloc_matches", str(tmp_path / "hloc" / "matches.h5"), "--pairs",
                               str(tmp_path / "pairs.txt")], capture_output=True, text=True)

    ok = run("".join(f"{a} {b}\n" for a, b in raw), tmp_path / "db.db")
    assert ok.returncode == 0, ok.stderr
    with sqlite3.connect(tmp_path / "db.db") as c:
        rows = dict(c.execute("SELECT name, k.rows FROM images JOIN keypoints k USING (image_id)"))
    assert rows["e.png"] == 0 and rows["a.png"] > 100
    bad = run("a.png b.png\nb.png d.png\n", tmp_path / "new.db")  # (b, d) is not in matches.h5.
    assert bad.returncode == 1 and "no entry for pair 'b.png d.png'" in bad.stderr, bad.stderr
    assert (tmp_path / "new.db").exists()  # Its committed images stay for --resume.
