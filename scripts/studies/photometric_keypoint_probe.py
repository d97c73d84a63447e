#!/usr/bin/env python3
"""Does a photometric alignment pay on top of --refine_keypoints? A probe, not a product step.

Usage: photometric_keypoint_probe.py REFINED_DB QUANTIZED_DB IMAGE_DIR OUTPUT_DB
           [--iterations 20] [--radius 3] [--sigma 0.7] [--prior 0.02]
REFINED_DB: a database written with --refine_keypoints; QUANTIZED_DB: the same job without it
(the same keypoint ids), whose positions bound every move to max_error = 4 px as the
refinement's are. OUTPUT_DB: a copy of REFINED_DB with the keypoints moved so that, for every
written match, the (2 radius + 1)^2 patches around its two keypoints agree, the second warped by
the local affine map of the pair's matches (a fit on the 16 nearest); intensities smoothed by
sigma, each patch normalized (zero mean, unit variance), Gauss-Newton steps for all keypoints
at once (Jacobi, half steps of at most 0.5 px), each match weighted down by its normalized
cross-correlation (none below 0.5), a pull to the refined position with `prior` times the
keypoint's own weight. Then run the same verification and triangulation on OUTPUT_DB as on
REFINED_DB (docs/quantization.md "Sub-pixel keypoints" reports what it gave).
"""
import argparse
import shutil
import sqlite3

import cv2
import numpy as np
from scipy.ndimage import map_coordinates
from scipy.spatial import cKDTree

PAIR_ID_BASE = 2147483647  # COLMAP's pair_id = id1 * base + id2.


def read_keypoints(db):
    rows = db.execute("SELECT image_id, rows, cols, data FROM keypoints").fetchall()
    if any(c != 2 for _, _, c, _ in rows):
        raise SystemExit("keypoints with more than x, y columns: written back as x, y only, so refused")
    return {i: np.frombuffer(d, np.float32).reshape(r, c).astype(np.float64).copy() for i, r, c, d in rows}


def local_maps(p0, p1, k=16):
    """Affine map image 0 -> image 1 around every match, fitted on its k nearest."""
    k = min(k, len(p0))
    _, near = cKDTree(p0).query(p0, k)
    maps = np.empty((len(p0), 2, 2))
    for j in range(len(p0)):
        a = np.c_[p0[near[j]] - p0[j], np.ones(k)]
        solution, *_ = np.linalg.lstsq(a, p1[near[j]] - p1[j], rcond=None)
        m = solution[:2].T
        det = np.linalg.det(m) if np.all(np.isfinite(m)) else 0
        maps[j] = m if 0.2 < abs(det) < 5 else np.eye(2)
    return maps


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for name in ("refined_db", "quantized_db", "image_dir", "output_db"):
        parser.add_argument(name)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--radius", type=int, default=3)
    parser.add_argument("--sigma", type=float, default=0.7)
    parser.add_argument("--prior", type=float, default=0.02)
    args = parser.parse_args()
    shutil.copy(args.refined_db, args.output_db)  # Fails loudly on a mistyped path.
    db = sqlite3.connect(args.output_db)
    names = dict(db.execute("SELECT image_id, name FROM images"))
    refined = read_keypoints(db)
    quantized = read_keypoints(sqlite3.connect(f"file:{args.quantized_db}?mode=ro", uri=True))
    images = {}
    for image_id, name in names.items():
        image = cv2.imread(f"{args.image_dir}/{name}", cv2.IMREAD_GRAYSCALE).astype(np.float32) / 255
        if args.sigma > 0:
            image = cv2.GaussianBlur(image, (0, 0), args.sigma)
        gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=1) * 0.5
        gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=1) * 0.5
        images[image_id] = (image, gx, gy)
    ids = sorted(refined)
    offset = dict(zip(ids, np.cumsum([0] + [len(refined[i]) for i in ids[:-1]])))
    x = np.concatenate([refined[i] for i in ids])
    start = x.copy()
    bound = np.concatenate([quantized[i] for i in ids])
    owner = np.concatenate([np.full(len(refined[i]), i) for i in ids])
    n = len(x)
    ends_a, ends_b, maps = [], [], []
    for pair_id, rows, cols, data in db.execute("SELECT pair_id, rows, cols, data FROM matches WHERE rows >= 6"):
        id2 = pair_id % PAIR_ID_BASE
        id1 = (pair_id - id2) // PAIR_ID_BASE
        m = np.frombuffer(data, np.uint32).reshape(rows, cols)
        maps.append(local_maps(refined[id1][m[:, 0]], refined[id2][m[:, 1]]))
        ends_a.append(offset[id1] + m[:, 0])
        ends_b.append(offset[id2] + m[:, 1])
    ea, eb, ej = np.concatenate(ends_a), np.concatenate(ends_b), np.concatenate(maps)
    # Every match both ways: the patch is laid out around the keypoint that moves.
    da, db_, dj = np.r_[ea, eb], np.r_[eb, ea], np.r_[ej, np.linalg.inv(ej)]
    g = np.arange(-args.radius, args.radius + 1, dtype=np.float64)
    offsets = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    window = np.exp(-(offsets ** 2).sum(1) / (2 * (args.radius / 1.5) ** 2))

    def sample(which, points):
        values = [np.zeros(points.shape[:2]) for _ in range(3)]
        for image_id in np.unique(which):
            s = which == image_id
            coords = [points[s][..., 1].ravel() - 0.5, points[s][..., 0].ravel() - 0.5]  # COLMAP pixels
            for v, layer in zip(values, images[image_id]):
                v[s] = map_coordinates(layer, coords, order=1, mode="nearest").reshape(-1, points.shape[1])
        return values

    def normalized(v):
        mean = (v * window).sum(1, keepdims=True) / window.sum()
        sd = np.sqrt(((v - mean) ** 2 * window).sum(1, keepdims=True) / window.sum()) + 1e-3
        return (v - mean) / sd, sd

    for iteration in range(args.iterations):
        ia, gxa, gya = sample(owner[da], x[da][:, None, :] + offsets[None])
        ib, _, _ = sample(owner[db_], x[db_][:, None, :] + np.einsum("eij,pj->epi", dj, offsets))
        na, sa = normalized(ia)
        nb, _ = normalized(ib)
        r = na - nb
        ncc = 1 - (r ** 2 * window).sum(1) / window.sum() / 2
        w = np.where(ncc > 0.5, 1.0 / (1 + ((1 - ncc) / 0.2) ** 2), 0.0)
        gx, gy = gxa / sa, gya / sa
        h11 = np.bincount(da, w * (window * gx * gx).sum(1), n)
        h12 = np.bincount(da, w * (window * gx * gy).sum(1), n)
        h22 = np.bincount(da, w * (window * gy * gy).sum(1), n)
        b1 = np.bincount(da, w * (window * gx * r).sum(1), n)
        b2 = np.bincount(da, w * (window * gy * r).sum(1), n)
        prior = args.prior * (h11 + h22) / 2 + 1e-6
        b1 += prior * (x[:, 0] - start[:, 0])
        b2 += prior * (x[:, 1] - start[:, 1])
        h11 += prior
        h22 += prior
        det = h11 * h22 - h12 ** 2
        step = 0.5 * np.c_[-(h22 * b1 - h12 * b2) / det, -(-h12 * b1 + h11 * b2) / det]
        step[~np.isfinite(step).all(1)] = 0
        length = np.linalg.norm(step, axis=1)
        step[length > 0.5] *= (0.5 / length[length > 0.5])[:, None]
        x += step
        moved = x - bound
        far = np.linalg.norm(moved, axis=1) > 4.0
        x[far] = bound[far] + moved[far] * (4.0 / np.linalg.norm(moved[far], axis=1))[:, None]
        observed = np.bincount(da, minlength=n) > 0
        print(f"iteration {iteration}: mean NCC {ncc.mean():.3f}, median move from the refined position "
              f"{np.median(np.linalg.norm(x - start, axis=1)[observed]):.3f} px", flush=True)
    for image_id in ids:
        moved = x[offset[image_id]:offset[image_id] + len(refined[image_id])].astype(np.float32)
        db.execute("UPDATE keypoints SET data = ? WHERE image_id = ?", (moved.tobytes(), image_id))
    db.commit()


if __name__ == "__main__":
    main()
