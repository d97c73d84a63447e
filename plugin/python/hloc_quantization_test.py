"""cgmatch's quantization against hloc's own recorded outputs (../shared/data/hloc_golden).

Each golden case holds raw two-view matches and, for six configurations, the features.h5 and
matches.h5 that hloc's `match_dense.match_and_assign` wrote from them (hloc c13273b, NumPy
1.24.2, SciPy 1.10.1; the folder's README says how). Every case x configuration goes through
the CLI (`database create` + `import-matches` + `export-hloc`) and through the Python module
(`cgmatch.import_matches` + `export_hloc`), and the files must equal hloc's bit for bit: per
image `keypoints` (float32) and `score` (float64), per listed pair `matches0` (int32) and
`matching_scores0` (float16), and the same set of images and pairs. No hloc code is needed.
"""
import os
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

import cgmatch

SHARED = Path(os.environ.get("CGMATCH_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
GOLDEN = SHARED / "hloc_golden"
CLI = os.environ["CGMATCH_BIN"]

CASES = ["edge", "random_uniform", "random_snapped", "cap_8192", "temple", "leuven"]
CONFIGS = {  # name: (cell_size, max_error, max_keypoints), as the golden README's table.
    "loftr-8192": (1, 1, 8192),
    "loftr_aachen-8192": (8, 2, 8192),
    "loftr_superpoint-8192": (4, 4, 8192),
    "cgmatch-8192": (8, 4, 8192),
    "cgmatch-0": (8, 4, 0),
    "cgmatch-50": (8, 4, 50),
}

if not GOLDEN.is_dir():
    pytest.fail(f"{GOLDEN} is missing (set CGMATCH_SHARED_DATA)", pytrace=False)


def names_to_pair(name0, name1):
    """hloc.utils.parsers.names_to_pair: '/' becomes '-' in each name, joined by '/'."""
    return "/".join(n.replace("/", "-") for n in (name0, name1))


def listed_pairs(case):
    lines = (GOLDEN / case / "pairs.txt").read_text().splitlines()
    return [tuple(line.split()) for line in lines if line.strip() and not line.startswith("#")]


def image_names(case):
    lines = (GOLDEN / case / "images.txt").read_text().splitlines()
    return [line.split()[0] for line in lines if line.strip() and not line.startswith("#")]


def read_files(folder):
    """{image name: (keypoints N x 2 float32, score)} and {pair key: (matches0, scores0)}."""
    images, pairs = {}, {}
    with h5py.File(folder / "features.h5", "r") as fd:
        def image(name, obj):
            if isinstance(obj, h5py.Group) and "keypoints" in obj:
                score = obj["score"] if "score" in obj else None
                images[name] = (obj["keypoints"], None if score is None else score[()])
        fd.visititems(image)
        images = {n: (k.shape, k.dtype, k[()], s) for n, (k, s) in images.items()}
    with h5py.File(folder / "matches.h5", "r") as fd:
        def pair(name, obj):
            if isinstance(obj, h5py.Group) and "matches0" in obj:
                pairs[name] = (obj["matches0"][()], obj["matching_scores0"][()])
        fd.visititems(pair)
    return images, pairs


def assert_same_as_hloc(case, config, ours_folder, route):
    theirs_images, theirs_pairs = read_files(GOLDEN / case / "hloc" / config)
    ours_images, ours_pairs = read_files(ours_folder)
    where = f"{case} / {config} ({route})"
    assert sorted(ours_images) == sorted(theirs_images), f"{where}: images {sorted(ours_images)}"
    assert set(theirs_images) <= set(image_names(case))
    for name, (shape, dtype, kp, score) in theirs_images.items():
        o_shape, o_dtype, o_kp, o_score = ours_images[name]
        at = f"{where}, image {name}"
        # hloc's own shape, also for an image without keypoints ((0,), not (0, 2)).
        assert (o_shape, o_dtype) == (shape, dtype), f"{at}: keypoints {o_shape} {o_dtype}, hloc {shape} {dtype}"
        kp, o_kp = kp.reshape(-1, 2), o_kp.reshape(-1, 2)
        differ = np.flatnonzero((kp.view(np.uint32) != o_kp.view(np.uint32)).any(axis=1))
        assert len(differ) == 0, f"{at}: {len(differ)} of {len(kp)} keypoints differ, first rows {differ[:5]}"
        assert o_score is not None, f"{at}: no 'score' dataset (hloc has {score.shape} {score.dtype})"
        assert o_score.dtype == score.dtype and o_score.shape == score.shape, f"{at}: score {o_score.dtype} {o_score.shape}"
        differ = np.flatnonzero(score.view(np.uint64) != o_score.view(np.uint64))
        assert len(differ) == 0, f"{at}: {len(differ)} scores differ, first {differ[:5]}"
    expected_keys = [names_to_pair(a, b) for a, b in listed_pairs(case)]
    assert sorted(ours_pairs) == sorted(theirs_pairs) == sorted(set(expected_keys)), f"{where}: pairs {sorted(ours_pairs)}"
    for key, (m0, s0) in theirs_pairs.items():
        o_m0, o_s0 = ours_pairs[key]
        at = f"{where}, pair {key}"
        assert o_m0.dtype == m0.dtype == np.int32 and o_s0.dtype == s0.dtype == np.float16, f"{at}: dtypes"
        assert o_m0.shape == m0.shape and o_s0.shape == s0.shape, f"{at}: length {o_m0.shape}, hloc {m0.shape}"
        differ = np.flatnonzero(m0 != o_m0)
        assert len(differ) == 0, f"{at}: {len(differ)} of {len(m0)} matches0 entries differ, first {differ[:5]}"
        differ = np.flatnonzero(s0.view(np.uint16) != o_s0.view(np.uint16))
        assert len(differ) == 0, f"{at}: {len(differ)} float16 scores differ, first {differ[:5]}"


def run_cli(*args):
    done = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, f"cgmatch {' '.join(map(str, args))}: {done.stderr}"


def quantize_with_cli(case, config, tmp):
    cell, err, max_kps = CONFIGS[config]
    tmp.mkdir(parents=True, exist_ok=True)
    db, images = tmp / "db.db", GOLDEN / case / "images"
    run_cli("database", "create", "--database_path", db, "--image_path", images)
    run_cli("import-matches", "--database_path", db, "--image_path", images, "--matches_path",
            GOLDEN / case / "matches.txt", "--cell_size", cell, "--max_error", err, "--max_keypoints", max_kps)
    run_cli("export-hloc", "--database_path", db, "--output_path", tmp / "out")
    return tmp / "out"


def raw_from_golden(case, config):
    """The pairs' raw matches, as hloc's match_dense wrote them (hloc pixels, float32)."""
    raw = {}
    with h5py.File(GOLDEN / case / "hloc" / config / "matches.h5", "r") as fd:
        for a, b in listed_pairs(case):
            grp = fd[names_to_pair(a, b)]
            raw[(a, b)] = tuple(np.asarray(grp[k][()], np.float32) for k in ("keypoints0", "keypoints1", "scores"))
    return raw


def quantize_with_python(case, config, tmp):
    cell, err, max_kps = CONFIGS[config]
    tmp.mkdir(parents=True, exist_ok=True)
    db = tmp / "db.db"
    cgmatch.import_matches(str(db), raw_from_golden(case, config), image_path=str(GOLDEN / case / "images"),
                           cell_size=float(cell), max_error=float(err), max_keypoints=max_kps)
    cgmatch.export_hloc(str(db), str(tmp / "out"))
    return tmp / "out"


@pytest.mark.parametrize("config", list(CONFIGS))
@pytest.mark.parametrize("case", CASES)
def test_cli_writes_what_hloc_wrote(tmp_path, case, config):
    assert_same_as_hloc(case, config, quantize_with_cli(case, config, tmp_path), "CLI")


@pytest.mark.parametrize("config", list(CONFIGS))
@pytest.mark.parametrize("case", CASES)
def test_python_writes_what_hloc_wrote(tmp_path, case, config):
    assert_same_as_hloc(case, config, quantize_with_python(case, config, tmp_path), "Python")


def test_presets_are_hlocs_confs(tmp_path):
    """`preset=` gives the same files as the preset's (cell_size, max_error) spelled out."""
    presets = {"loftr": "loftr-8192", "loftr_aachen": "loftr_aachen-8192",
               "loftr_superpoint": "loftr_superpoint-8192", "cgmatch": "cgmatch-8192"}
    for preset, config in presets.items():
        db = tmp_path / f"{preset}.db"
        cgmatch.import_matches(str(db), raw_from_golden("edge", config), image_path=str(GOLDEN / "edge" / "images"),
                               preset=preset)
        cgmatch.export_hloc(str(db), str(tmp_path / preset))
        assert_same_as_hloc("edge", config, tmp_path / preset, f"preset {preset}")


def file_bytes_of_datasets(folder):
    out = {}
    for file in ("features.h5", "matches.h5"):
        with h5py.File(folder / file, "r") as fd:
            fd.visititems(lambda name, obj: out.__setitem__((file, name), obj[()].tobytes())
                          if isinstance(obj, h5py.Dataset) else None)
    return out


def test_the_same_input_gives_the_same_files_every_time(tmp_path):
    """Determinism beyond the golden set: two runs, and CLI against Python, agree dataset for
    dataset (the case with the most ties)."""
    a = quantize_with_cli("random_snapped", "cgmatch-50", tmp_path / "a")
    b = quantize_with_cli("random_snapped", "cgmatch-50", tmp_path / "b")
    c = quantize_with_python("random_snapped", "cgmatch-50", tmp_path / "c")
    assert file_bytes_of_datasets(a) == file_bytes_of_datasets(b) == file_bytes_of_datasets(c)


def test_hlocs_own_files_import_back_as_they_are(tmp_path):
    """hloc's features.h5 / matches.h5 into a database with `import-matches --hloc_*`: the
    export gives hloc's files back (also the image hloc left without keypoints, shape (0,));
    a pair missing from matches.h5 is an error that keeps what was committed."""
    import sqlite3

    golden = GOLDEN / "edge" / "hloc" / "cgmatch-8192"
    images = GOLDEN / "edge" / "images"

    def run(pairs_text, db):
        (tmp_path / "pairs.txt").write_text(pairs_text)
        return subprocess.run([CLI, "import-matches", "--database_path", str(db), "--image_path", str(images),
                               "--hloc_features", str(golden / "features.h5"), "--hloc_matches",
                               str(golden / "matches.h5"), "--pairs", str(tmp_path / "pairs.txt")],
                              capture_output=True, text=True)

    ok = run((GOLDEN / "edge" / "pairs.txt").read_text(), tmp_path / "db.db")
    assert ok.returncode == 0, ok.stderr
    with sqlite3.connect(tmp_path / "db.db") as c:
        rows = dict(c.execute("SELECT name, k.rows FROM images JOIN keypoints k USING (image_id)"))
    assert rows["lonely/g.png"] == 0 and rows["rig/left/a.png"] > 100
    run_cli("export-hloc", "--database_path", tmp_path / "db.db", "--output_path", tmp_path / "out")
    assert_same_as_hloc("edge", "cgmatch-8192", tmp_path / "out", "hloc files imported")
    bad = run("rig/left/a.png rig/right/b.png\nc.png lonely/g.png\n", tmp_path / "new.db")  # Not in matches.h5.
    assert bad.returncode == 1 and "no entry for pair 'c.png lonely/g.png'" in bad.stderr, bad.stderr
    assert (tmp_path / "new.db").exists()  # Its committed images stay for --resume.
