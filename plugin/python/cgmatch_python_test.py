"""The `cgmatch` Python module against the `cgmatch` CLI on the same inputs (ctest runs this
with PYTHONPATH set to build/python and CGMATCH_BIN to the CLI)."""
import json
import os
import struct
import sqlite3
import subprocess
from pathlib import Path

import cv2
import h5py
import numpy as np
import pytest

import cgmatch

CLI = os.environ["CGMATCH_BIN"]


def run(*args):
    result = subprocess.run([CLI, *args], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
    return result


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    root = tmp_path_factory.mktemp("example")
    run("example", "--output_path", str(root), "--num_images", "4")
    return root


def read_raw_matches(path):
    """The CLI's raw-matches text (COLMAP pixel convention), as arrays per pair."""
    blocks, current = {}, None
    for line in open(path):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        if len(fields) == 2:
            current = (fields[0], fields[1])
            blocks[current] = []
        else:
            blocks[current].append([float(v) for v in fields])
    return {k: np.array(v, dtype=np.float32).reshape(-1, 5) for k, v in blocks.items()}


def test_match_equals_match_pair(example, tmp_path):
    images = example / "images"
    a = cv2.imread(str(images / "view_00.png"), cv2.IMREAD_GRAYSCALE)
    b = cv2.imread(str(images / "view_01.png"), cv2.IMREAD_GRAYSCALE)
    matcher = cgmatch.Matcher(match_threshold=0)  # The shipped weights, as the CLI's default.
    pred = matcher.match(a, b)
    assert pred["keypoints0"].dtype == np.float32 and pred["keypoints0"].shape[1] == 2
    assert pred["keypoints0"].shape == pred["keypoints1"].shape
    assert pred["scores"].shape == (pred["keypoints0"].shape[0],)
    assert len(pred["scores"]) > 0
    run("match-pair", str(images / "view_00.png"), str(images / "view_01.png"), "--config", "cgmatch_tiny",
        "--match_threshold", "0", "--output", str(tmp_path / "m.txt"))
    cli = read_raw_matches(tmp_path / "m.txt")[(str(images / "view_00.png"), str(images / "view_01.png"))]
    # The same matches, in hloc's convention (COLMAP's - 0.5).
    np.testing.assert_array_equal(pred["keypoints0"] + np.float32(0.5), cli[:, 0:2])
    np.testing.assert_array_equal(pred["keypoints1"] + np.float32(0.5), cli[:, 2:4])
    np.testing.assert_array_equal(pred["scores"], cli[:, 4])
    # hloc feeds images as floats in [0, 1].
    again = matcher.match(a.astype(np.float32) / 255.0, b.astype(np.float32) / 255.0)
    np.testing.assert_array_equal(again["keypoints1"], pred["keypoints1"])


def test_scale_search_equals_the_cli(example, tmp_path):
    images = example / "images"
    a = cv2.imread(str(images / "view_00.png"), cv2.IMREAD_GRAYSCALE)
    b = cv2.imread(str(images / "view_01.png"), cv2.IMREAD_GRAYSCALE)
    pred = cgmatch.Matcher(match_threshold=0, scale_search=[2]).match(a, b)
    run("match-pair", str(images / "view_00.png"), str(images / "view_01.png"), "--match_threshold", "0",
        "--scale_search", "2", "--output", str(tmp_path / "m.txt"))
    cli = read_raw_matches(tmp_path / "m.txt")[(str(images / "view_00.png"), str(images / "view_01.png"))]
    np.testing.assert_array_equal(pred["keypoints1"] + np.float32(0.5), cli[:, 2:4])
    np.testing.assert_array_equal(pred["scores"], cli[:, 4])
    assert pred["relative_scale"] in (1.0, 2.0, 0.5) and isinstance(pred["scale_searched"], bool)
    assert "scale search 2" in cgmatch.Matcher(scale_search=[2]).describe()
    with pytest.raises(ValueError, match="scale_search factors must be in"):
        cgmatch.Matcher(scale_search=[0.5])


def test_bad_arguments_raise_with_one_line_messages(tmp_path):
    matcher = cgmatch.Matcher(weights="random", config="cgmatch_tiny")
    with pytest.raises(ValueError, match="image0: expected a 2-D grayscale array, got 3 dimensions"):
        matcher.match(np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.uint8))
    with pytest.raises(ValueError, match=r"image1: floating-point pixels must lie in \[0, 1\]"):
        matcher.match(np.zeros((64, 64), np.float32), np.full((64, 64), 2.0, np.float32))
    with pytest.raises(RuntimeError, match="missing.safetensors"):
        cgmatch.Matcher(weights=str(tmp_path / "missing.safetensors"))
    # The shipped weights with one NaN in the first tensor's bytes.
    shipped = Path(cgmatch.Matcher().describe().split("(", 1)[1].split(",", 1)[0])
    data = bytearray(shipped.read_bytes())
    header_length = struct.unpack("<Q", data[:8])[0]
    header = json.loads(data[8:8 + header_length])
    name, entry = next((k, v) for k, v in sorted(header.items()) if k != "__metadata__" and v["dtype"] == "F32")
    start = 8 + header_length + entry["data_offsets"][0]
    data[start:start + 4] = struct.pack("<f", float("nan"))
    (tmp_path / "nan.safetensors").write_bytes(bytes(data))
    with pytest.raises(RuntimeError, match=f"tensor '{name}' holds NaN or infinite values") as error:
        cgmatch.Matcher(weights=str(tmp_path / "nan.safetensors"))
    assert "\n" not in str(error.value)


def test_import_and_export_equal_the_cli(example, tmp_path):
    matches = read_raw_matches(example / "matches.txt")
    arrays = {k: (v[:, 0:2] - np.float32(0.5), v[:, 2:4] - np.float32(0.5), v[:, 4].copy()) for k, v in matches.items()}
    stats = cgmatch.import_matches(str(tmp_path / "py.db"), arrays, image_path=str(example / "images"))
    assert stats["num_pairs"] == len(matches) and stats["num_pairs_failed"] == 0
    run("import-matches", "--database_path", str(tmp_path / "cli.db"), "--image_path", str(example / "images"),
        "--matches_path", str(example / "matches.txt"))

    def dump(path):
        with sqlite3.connect(path) as db:
            return (db.execute("SELECT image_id, name FROM images ORDER BY image_id").fetchall(),
                    db.execute("SELECT image_id, rows, data FROM keypoints ORDER BY image_id").fetchall(),
                    db.execute("SELECT pair_id, rows, data FROM matches ORDER BY pair_id").fetchall())

    assert dump(tmp_path / "py.db") == dump(tmp_path / "cli.db")
    # Resuming a complete job changes nothing.
    again = cgmatch.import_matches(str(tmp_path / "py.db"), arrays, resume=True)
    assert again["num_pairs_resumed"] == len(matches)

    out = cgmatch.export_hloc(str(tmp_path / "py.db"), str(tmp_path / "py_hloc"))
    assert out["num_images"] == 4 and out["num_pairs"] == len(matches)
    run("export-hloc", "--database_path", str(tmp_path / "cli.db"), "--output_path", str(tmp_path / "cli_hloc"))
    for name in ("features.h5", "matches.h5"):
        with h5py.File(tmp_path / "py_hloc" / name, "r") as p, h5py.File(tmp_path / "cli_hloc" / name, "r") as c:
            keys = []
            p.visit(lambda k: keys.append(k) if isinstance(p[k], h5py.Dataset) else None)
            assert keys
            for key in keys:
                np.testing.assert_array_equal(p[key][()], c[key][()])


def test_refine_keypoints_equals_the_cli_and_keeps_the_matches(example, tmp_path):
    matches = read_raw_matches(example / "matches.txt")
    arrays = {k: (v[:, 0:2] - np.float32(0.5), v[:, 2:4] - np.float32(0.5), v[:, 4].copy()) for k, v in matches.items()}
    images = str(example / "images")
    plain = cgmatch.import_matches(str(tmp_path / "plain.db"), arrays, image_path=images)
    refined = cgmatch.import_matches(str(tmp_path / "py.db"), arrays, image_path=images, refine_keypoints=True)
    assert plain["num_keypoints_refined"] == 0 and refined["num_keypoints_refined"] > 0
    run("import-matches", "--database_path", str(tmp_path / "cli.db"), "--image_path", images,
        "--matches_path", str(example / "matches.txt"), "--refine_keypoints")

    def table(path, name):
        with sqlite3.connect(path) as db:
            return db.execute(f"SELECT * FROM {name} ORDER BY 1").fetchall()

    assert table(tmp_path / "py.db", "keypoints") == table(tmp_path / "cli.db", "keypoints")
    assert table(tmp_path / "py.db", "keypoints") != table(tmp_path / "plain.db", "keypoints")
    assert table(tmp_path / "py.db", "matches") == table(tmp_path / "plain.db", "matches")
    for (_, rows, cols, data), (_, plain_rows, _, plain_data) in zip(table(tmp_path / "py.db", "keypoints"),
                                                                      table(tmp_path / "plain.db", "keypoints")):
        assert rows == plain_rows
        moved = np.frombuffer(data, np.float32).reshape(rows, cols)[:, :2]
        quantized = np.frombuffer(plain_data, np.float32).reshape(rows, cols)[:, :2]
        assert np.all(np.linalg.norm(moved - quantized, axis=1) <= 4.0 + 1e-4)
    # Every raw match as evidence (refine_epipolar_px=0) is the CLI's --refine_epipolar_px 0, and
    # another result: the example's outliers then count.
    cgmatch.import_matches(str(tmp_path / "py_all.db"), arrays, image_path=images, refine_keypoints=True,
                           refine_epipolar_px=0)
    run("import-matches", "--database_path", str(tmp_path / "cli_all.db"), "--image_path", images,
        "--matches_path", str(example / "matches.txt"), "--refine_keypoints", "--refine_epipolar_px", "0")
    assert table(tmp_path / "py_all.db", "keypoints") == table(tmp_path / "cli_all.db", "keypoints")
    assert table(tmp_path / "py_all.db", "keypoints") != table(tmp_path / "py.db", "keypoints")
    with pytest.raises(ValueError, match="refine_epipolar_px must be >= 0"):
        cgmatch.import_matches(str(tmp_path / "bad.db"), arrays, image_path=images, refine_keypoints=True,
                               refine_epipolar_px=-1)


def test_import_errors_are_exceptions_not_crashes(example, tmp_path):
    k = np.zeros((3, 2), np.float32)
    s = np.ones(3, np.float32)
    with pytest.raises(ValueError, match="give the image path"):
        cgmatch.import_matches(str(tmp_path / "a.db"), {("view_00.png", "view_01.png"): (k, k, s)})
    with pytest.raises(ValueError, match=r"pair 'view_00.png view_01.png': expected keypoints0 and keypoints1 of shape"):
        cgmatch.import_matches(str(tmp_path / "b.db"), {("view_00.png", "view_01.png"): (k, k, np.ones(2, np.float32))},
                               image_path=str(example / "images"))
    with pytest.raises(ValueError, match=r"pair 'view_00.png view_01.png': keypoints0 is not an array of numbers"):
        cgmatch.import_matches(str(tmp_path / "e.db"), {("view_00.png", "view_01.png"): ("x", k, s)},
                               image_path=str(example / "images"))
    outside = np.full((3, 2), 5000, np.float32)
    with pytest.raises(RuntimeError, match="lies outside the images"):
        cgmatch.import_matches(str(tmp_path / "c.db"), {("view_00.png", "view_01.png"): (outside, k, s)},
                               image_path=str(example / "images"))
    # A failed first import leaves no database behind, as the CLI's import-matches (one step).
    assert not (tmp_path / "a.db").exists() and not (tmp_path / "c.db").exists()
    (tmp_path / "outside.txt").write_text("view_00.png view_01.png\n5000 5000 1 1 1\n")
    failed = subprocess.run([CLI, "import-matches", "--database_path", str(tmp_path / "c_cli.db"), "--image_path",
                             str(example / "images"), "--matches_path", str(tmp_path / "outside.txt")],
                            capture_output=True, text=True)
    assert failed.returncode != 0 and "lies outside the images" in failed.stderr
    assert not (tmp_path / "c_cli.db").exists()
    with pytest.raises(RuntimeError, match="image 'missing.png' is neither in"):
        cgmatch.import_matches(str(tmp_path / "f.db"), {("view_00.png", "missing.png"): (k, k, s)},
                               image_path=str(example / "images"))
    with pytest.raises(ValueError, match="max_error must be > 0"):
        cgmatch.import_matches(str(tmp_path / "d.db"), {}, max_error=-1)
    with pytest.raises(ValueError, match="the centroid rule needs max_error <= cell_size"):
        cgmatch.import_matches(str(tmp_path / "d.db"), {}, cell_size=2, max_error=4, quantization="centroid")
    with pytest.raises(ValueError, match="unknown preset 'sift'"):
        cgmatch.import_matches(str(tmp_path / "d.db"), {}, preset="sift")
    with pytest.raises(ValueError, match="unknown quantization rule 'mean'"):
        cgmatch.import_matches(str(tmp_path / "d.db"), {}, quantization="mean")
    with pytest.raises(RuntimeError, match="database does not exist"):
        cgmatch.export_hloc(str(tmp_path / "missing.db"), str(tmp_path / "out"))


def test_reconstruct_gives_the_clis_database_and_model(tmp_path):
    """cgmatch.reconstruct and `cgmatch reconstruct` with their (shared) defaults on three
    fountain-P11 views: the same keypoints and matches, and every view registered."""
    shared = Path(os.environ.get("CGMATCH_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
    fountain = shared / "multiview" / "strecha_fountain-P11" / "images"
    if not fountain.is_dir():
        pytest.fail(f"{fountain} is missing (set CGMATCH_SHARED_DATA)", pytrace=False)
    images = tmp_path / "images"
    images.mkdir()
    for name in ("0003.jpg", "0004.jpg", "0005.jpg"):
        (images / name).write_bytes((fountain / name).read_bytes())
    ours = cgmatch.reconstruct(str(images), str(tmp_path / "py"))
    run("reconstruct", "--image_path", str(images), "--output_path", str(tmp_path / "cli"))
    assert ours["num_images"] == 3 and ours["num_pairs"] == 3
    assert [s["name"] for s in ours["stages"]] == ["database", "pairs", "match", "verify", "map"]
    assert ours["models"][0]["num_registered"] == 3, ours

    def tables(db):
        with sqlite3.connect(db) as c:
            return (sorted(c.execute("SELECT image_id, rows, data FROM keypoints")),
                    sorted(c.execute("SELECT pair_id, rows, data FROM matches")),
                    sorted(c.execute("SELECT camera_id, model, params FROM cameras")))

    assert tables(tmp_path / "py" / "database.db") == tables(tmp_path / "cli" / "database.db")
    with pytest.raises(ValueError, match="holds an earlier reconstruction"):
        cgmatch.reconstruct(str(images), str(tmp_path / "py"))
    again = cgmatch.reconstruct(str(images), str(tmp_path / "py"), resume=True)
    assert all(s["resumed"] for s in again["stages"]) and again["models"][0]["num_registered"] == 3


def test_retrieve_pairs_equals_the_cli(tmp_path):
    """cgmatch.retrieve_pairs and `cgmatch pairs retrieval` (same defaults): the same pairs; a
    second call reuses the stored descriptors."""
    shared = Path(os.environ.get("CGMATCH_SHARED_DATA", Path(__file__).resolve().parents[3] / "shared" / "data"))
    images = tmp_path / "images"
    names = []
    for scene, folder in (("temple", "multiview/middlebury_templeSparseRing"), ("graf", "homography/oxford_graf")):
        source = shared / folder
        if not source.is_dir():
            pytest.fail(f"{source} is missing (set CGMATCH_SHARED_DATA)", pytrace=False)
        (images / scene).mkdir(parents=True)
        for f in sorted(source.glob("*.png"))[:6]:
            (images / scene / f.name).symlink_to(f)
            names.append(f"{scene}/{f.name}")
    names.sort()
    out = tmp_path / "cli_pairs.txt"
    subprocess.run([CLI, "pairs", "retrieval", "--image_path", str(images), "--num_matched", "3",
                    "--output_path", str(out)], check=True, capture_output=True)
    cli = [tuple(line.split()) for line in out.read_text().splitlines() if line.strip()]
    store = str(tmp_path / "descriptors.db")
    first = cgmatch.retrieve_pairs(str(images), names, num_matched=3, descriptors_path=store)
    assert first["pairs"] == cli
    assert first["num_computed"] == len(names) and first["dimension"] == 64 * 128
    again = cgmatch.retrieve_pairs(str(images), names, num_matched=3, descriptors_path=store)
    assert again["pairs"] == cli and again["num_computed"] == 0 and again["num_reused"] == len(names)
    with pytest.raises(RuntimeError, match="missing.png"):
        cgmatch.retrieve_pairs(str(images), names + ["temple/missing.png"], num_matched=3)


def test_hlocs_float16_global_descriptors_are_read(tmp_path):
    """hloc's extract_features writes global descriptors as float16 (as_half): they are read."""
    h5 = tmp_path / "global-feats.h5"
    with h5py.File(h5, "w") as f:
        for name, v in (("a.jpg", [1, 0, 0]), ("b.jpg", [0.9, 0.1, 0]), ("c.jpg", [0, 0.2, 1])):
            f.create_group(name).create_dataset("global_descriptor", data=np.array(v, np.float16))
    out = tmp_path / "pairs.txt"
    subprocess.run([CLI, "pairs", "retrieval", "--global_features", str(h5), "--num_matched", "1",
                    "--output_path", str(out)], check=True, capture_output=True)
    assert [tuple(l.split()) for l in out.read_text().splitlines()] == [("a.jpg", "b.jpg"), ("b.jpg", "a.jpg"),
                                                                      ("c.jpg", "b.jpg")]
