"""hloc's own `match_dense` running cgmatch as its model. It needs hloc itself: a checkout of
Hierarchical-Localization named by CGMATCH_HLOC_DIR, or an installed `hloc` package. Without
either, the module is skipped with one line (ctest reports it as skipped).

pycolmap is not packaged for Debian: where it cannot be imported, a stand-in that raises if
anything in it is used lets hloc's modules import (match_dense uses none of it). hloc's
DataLoader runs with num_workers=0: its 16 forked workers would fork a process whose OpenMP
pool is running.
"""
import importlib.util
import os
import subprocess
import sys
import types
from pathlib import Path

import h5py
import numpy as np
import pytest

CLI = os.environ["CGMATCH_BIN"]
HLOC_DIR = os.environ.get("CGMATCH_HLOC_DIR")
if HLOC_DIR:
    if not (Path(HLOC_DIR) / "hloc" / "match_dense.py").exists():
        pytest.fail(f"CGMATCH_HLOC_DIR={HLOC_DIR} is not a Hierarchical-Localization checkout "
                    "(no hloc/match_dense.py)", pytrace=False)
    sys.path.insert(0, HLOC_DIR)
elif importlib.util.find_spec("hloc") is None:
    pytest.skip("hloc not found: set CGMATCH_HLOC_DIR to a Hierarchical-Localization checkout "
                "or install hloc to run this test", allow_module_level=True)


class _Unavailable(types.ModuleType):
    """Names resolve (hloc's annotations mention pycolmap types) but nothing can be used."""

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)

        class Unusable:
            def __init__(self, *args, **kwargs):
                raise RuntimeError(f"pycolmap.{name} used, but pycolmap is a stand-in in this test")

            def __class_getitem__(cls, item):
                return cls

        Unusable.__name__ = name
        return Unusable


def _install_stand_ins():
    if importlib.util.find_spec("pycolmap") is None:
        stand_in = _Unavailable("pycolmap")
        stand_in.__version__ = "dev"  # hloc's import checks it; "dev" skips the version test.
        sys.modules["pycolmap"] = stand_in
    import torch

    loader = torch.utils.data.DataLoader

    class SerialLoader(loader):
        def __init__(self, *args, **kwargs):
            kwargs["num_workers"] = 0
            super().__init__(*args, **kwargs)

    torch.utils.data.DataLoader = SerialLoader


_install_stand_ins()
import cgmatch_hloc  # noqa: E402
from hloc import match_dense  # noqa: E402
from hloc.utils.io import get_keypoints, get_matches  # noqa: E402


def run(*args):
    result = subprocess.run([CLI, *args], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def test_match_dense_runs_cgmatch_and_sees_the_clis_matches(tmp_path):
    run("example", "--output_path", str(tmp_path / "ex"), "--num_images", "3")
    images = tmp_path / "ex" / "images"
    pairs = [("view_00.png", "view_01.png"), ("view_01.png", "view_02.png")]
    (tmp_path / "pairs.txt").write_text("".join(f"{a} {b}\n" for a, b in pairs))
    cgmatch_hloc.register()
    (tmp_path / "hloc").mkdir()  # hloc writes into an existing export_dir.
    conf = {
        "output": "matches-cgmatch",
        "model": {"name": "cgmatch", "match_threshold": 0.0},  # The shipped weights.
        "preprocessing": cgmatch_hloc.PREPROCESSING,
        "max_error": 4,
        "cell_size": 8,
    }
    features, matches = match_dense.main(conf, tmp_path / "pairs.txt", images, export_dir=tmp_path / "hloc")
    assert features.exists() and matches.exists()
    for a, b in pairs:
        run("match-pair", str(images / a), str(images / b), "--config", "cgmatch_tiny", "--match_threshold", "0",
            "--output", str(tmp_path / "m.txt"))
        cli = np.loadtxt(tmp_path / "m.txt", skiprows=2, dtype=np.float32).reshape(-1, 5)
        with h5py.File(matches, "r") as fd:
            group = fd[f"{a}/{b}"]
            # hloc stores the model's dense output before quantizing it: our network's matches,
            # in hloc's pixel convention.
            np.testing.assert_allclose(group["keypoints0"][()] + 0.5, cli[:, 0:2], rtol=0, atol=1e-4)
            np.testing.assert_allclose(group["keypoints1"][()] + 0.5, cli[:, 2:4], rtol=0, atol=1e-4)
            np.testing.assert_array_equal(group["scores"][()], cli[:, 4])
        m, scores = get_matches(matches, a, b)
        assert len(m) > 0 and len(m) == len(scores)
        assert m[:, 0].max() < len(get_keypoints(features, a))
    # hloc's files go back into a COLMAP database through cgmatch.
    run("import-matches", "--database_path", str(tmp_path / "db.db"), "--image_path", str(images), "--hloc_features",
        str(features), "--hloc_matches", str(matches), "--pairs", str(tmp_path / "pairs.txt"))


def test_match_dense_with_cgmatch_writes_the_files_of_cgmatch_match_and_export_hloc(tmp_path):
    """hloc's whole match_dense (network, aggregate_matches, assign_matches) with cgmatch as
    its model, against `cgmatch match` + `export-hloc`: keypoints, their scores, matches0
    and the float16 match scores are bit-identical; hloc's files imported back give
    cgmatch's database."""
    run("example", "--output_path", str(tmp_path / "ex"), "--num_images", "4")
    images = tmp_path / "ex" / "images"
    pairs = [("view_00.png", "view_01.png"), ("view_02.png", "view_01.png"), ("view_00.png", "view_02.png"),
             ("view_03.png", "view_02.png")]
    (tmp_path / "pairs.txt").write_text("".join(f"{a} {b}\n" for a, b in pairs))
    cgmatch_hloc.register()
    (tmp_path / "hloc").mkdir()
    conf = {**match_dense.confs["loftr_aachen"], "output": "matches-cgmatch",
            "model": {"name": "cgmatch", "match_threshold": 0.0}, "preprocessing": cgmatch_hloc.PREPROCESSING}
    features, matches = match_dense.main(conf, tmp_path / "pairs.txt", images, export_dir=tmp_path / "hloc")
    db = str(tmp_path / "db.db")
    run("match", "--database_path", db, "--image_path", str(images), "--pairs", str(tmp_path / "pairs.txt"),
        "--match_threshold", "0", "--preset", "loftr_aachen")
    run("export-hloc", "--database_path", db, "--output_path", str(tmp_path / "out"))
    with h5py.File(features, "r") as theirs, h5py.File(tmp_path / "out" / "features.h5", "r") as ours:
        for name in sorted({n for p in pairs for n in p}):
            for key in ("keypoints", "score"):
                t, o = theirs[name][key][()], ours[name][key][()]
                assert t.dtype == o.dtype and t.shape == o.shape, (name, key, t.dtype, o.dtype, t.shape, o.shape)
                assert np.array_equal(t.view(np.uint8), o.view(np.uint8)), (name, key)
    with h5py.File(matches, "r") as theirs, h5py.File(tmp_path / "out" / "matches.h5", "r") as ours:
        for a, b in pairs:
            for key in ("matches0", "matching_scores0"):
                t, o = theirs[f"{a}/{b}"][key][()], ours[f"{a}/{b}"][key][()]
                assert t.dtype == o.dtype and np.array_equal(t.view(np.uint8), o.view(np.uint8)), (a, b, key)
            assert (theirs[f"{a}/{b}"]["matches0"][()] >= 0).sum() > 50
    back = str(tmp_path / "back.db")
    run("import-matches", "--database_path", back, "--image_path", str(images), "--hloc_features", str(features),
        "--hloc_matches", str(matches), "--pairs", str(tmp_path / "pairs.txt"))
    import sqlite3

    def tables(path):
        with sqlite3.connect(path) as c:
            names = dict(c.execute("SELECT image_id, name FROM images"))
            kps = {names[i]: (r, d) for i, r, d in c.execute("SELECT image_id, rows, data FROM keypoints")}
            ms = {}
            for pair_id, rows, data in c.execute("SELECT pair_id, rows, data FROM matches"):
                n1, n2 = names[pair_id // 2147483647], names[pair_id % 2147483647]
                m = np.frombuffer(data or b"", np.uint32).reshape(-1, 2)
                if n1 > n2:  # Image ids may be given in another order: key by name.
                    n1, n2, m = n2, n1, m[:, ::-1]
                ms[(n1, n2)] = sorted(map(tuple, m.tolist()))
        return kps, ms

    assert tables(back) == tables(db)


def _shared_data():
    path = Path(os.environ.get("CGMATCH_SHARED_DATA", Path(__file__).resolve().parents[2] / ".." / "shared" / "data"))
    if not path.is_dir():
        pytest.skip("shared data not found: set CGMATCH_SHARED_DATA")
    return path


def test_hlocs_pairs_from_retrieval_reads_cgmatchs_descriptors_and_finds_its_pairs(tmp_path):
    """cgmatch's global-feats.h5 through hloc's own pairs_from_retrieval: the same pairs as
    `cgmatch pairs retrieval`, for every query, with hloc's query/database split too."""
    from hloc import pairs_from_retrieval

    shared = _shared_data()
    images = tmp_path / "images"
    for scene, folder in (("temple", "multiview/middlebury_templeSparseRing"), ("graf", "homography/oxford_graf"),
                          ("photos", "train_photos/kodak24")):
        (images / scene).mkdir(parents=True)
        for f in sorted((shared / folder).glob("*.png"))[:6]:
            (images / scene / f.name).symlink_to(f)
    h5 = tmp_path / "global-feats.h5"
    ours = tmp_path / "cgmatch_pairs.txt"
    run("pairs", "retrieval", "--image_path", str(images), "--num_matched", "4", "--output_path", str(ours),
        "--export_global_features", str(h5), "--num_threads", "2")
    theirs = tmp_path / "hloc_pairs.txt"
    pairs_from_retrieval.main(h5, theirs, num_matched=4)

    def by_query(path):
        ranked = {}
        for line in path.read_text().split("\n"):
            if line.strip():
                q, d = line.split()
                ranked.setdefault(q, []).append(d)
        return ranked

    assert by_query(theirs) == by_query(ours)
    # Queries by prefix, the database by list, as hloc's Aachen pipeline splits them.
    db_list = tmp_path / "db.txt"
    db_list.write_text("".join(f"{n}\n" for n in sorted(by_query(ours)) if not n.startswith("graf/")))
    pairs_from_retrieval.main(h5, theirs, num_matched=3, query_prefix="graf/", db_list=db_list)
    run("pairs", "retrieval", "--global_features", str(h5), "--num_matched", "3", "--query_prefix", "graf/",
        "--db_list", str(db_list), "--output_path", str(ours))
    assert by_query(theirs) == by_query(ours)
    assert len(by_query(ours)) == 6
