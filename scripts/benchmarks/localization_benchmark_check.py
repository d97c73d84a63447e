#!/usr/bin/env python3
"""Per query of a `cgmatch localize` log: its status, inliers, time, pose error against the GT
model, and how many of its retrieved images came from another scene (names are "scene/image").
A query is confidently wrong when localize reports it localized (not a fallback) and its pose
is outside the coarsest Aachen bin (5 m, 10 degrees): the failure a benchmark must not hide.

Usage: localization_benchmark_check.py --gt GT_MODEL_TXT --log LOCALIZE_LOG.csv --pairs PAIRS
"""
import argparse
import collections
import csv
import math
import os

import numpy as np


def rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * y * y - 2 * z * z, 2 * x * y - 2 * w * z, 2 * x * z + 2 * w * y],
                     [2 * x * y + 2 * w * z, 1 - 2 * x * x - 2 * z * z, 2 * y * z - 2 * w * x],
                     [2 * x * z - 2 * w * y, 2 * y * z + 2 * w * x, 1 - 2 * x * x - 2 * y * y]])


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--gt", required=True)
    parser.add_argument("--log", required=True)
    parser.add_argument("--pairs", required=True)
    args = parser.parse_args()
    gt = {}
    lines = [l for l in open(os.path.join(args.gt, "images.txt")) if not l.startswith("#")]
    for line in lines[0::2]:
        f = line.split()
        gt[f[9]] = (rot([float(v) for v in f[1:5]]), np.array([float(v) for v in f[5:8]]))
    retrieved = collections.defaultdict(list)
    for line in open(args.pairs):
        if line.strip():
            q, d = line.split()
            retrieved[q].append(d)
    wrong_poses, seconds = [], []
    print("| query | status | inliers | s | centre error m | rotation error deg | retrieved from other scenes |")
    for row in csv.DictReader(open(args.log)):
        name = row["name"]
        R_gt, t_gt = gt[name]
        R = rot([float(row[k]) for k in ("qw", "qx", "qy", "qz")])
        t = np.array([float(row[k]) for k in ("tx", "ty", "tz")])
        centre = np.linalg.norm(-R.T @ t + R_gt.T @ t_gt)
        cos = (np.trace(R @ R_gt.T) - 1) / 2
        angle = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
        scene = name.split("/")[0]
        others = sum(d.split("/")[0] != scene for d in retrieved[name])
        seconds.append(float(row["seconds"]))
        flag = ""
        if row["status"] == "localized" and (centre > 5 or angle > 10):
            wrong_poses.append(name)
            flag = " CONFIDENTLY WRONG"
        print(f"| {name} | {row['status']}{flag} | {row['num_inliers']} | {float(row['seconds']):.1f} | {centre:.3f} | "
              f"{angle:.2f} | {others} of {len(retrieved[name])} |")
    print(f"confidently wrong: {len(wrong_poses)} {wrong_poses}; "
          f"median {sorted(seconds)[len(seconds) // 2]:.1f} s per query (matching + estimation)")


if __name__ == "__main__":
    main()
