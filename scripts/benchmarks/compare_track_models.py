#!/usr/bin/env python3
"""Where two reconstructions of one database's keypoints differ, point by point.

Usage: compare_track_models.py MODEL_A MODEL_B
MODEL_A, MODEL_B: COLMAP models (binary or text folders) made from databases with the same
image ids and keypoint ids, e.g. the unrefined and the `--refine_keypoints` database of one job
(only positions differ). An observation is (image id, keypoint index). Prints, for each model,
its points, observations and points per track length; then how the points correspond: the
extra points of A that B joins into one (a point of B holding observations of k of A's points
joins k - 1), those it splits the other way round, and the points of either model that share
no observation with the other (lost, new). Where the rest correspond one to one, A's points
minus B's is joined - split + lost - new.
"""
import collections
import os
import subprocess
import sys
import tempfile


def read_points(model):
    """{point id: set of (image id, keypoint index)} from a model folder."""
    with tempfile.TemporaryDirectory() as text:
        if os.path.exists(os.path.join(model, "points3D.txt")):
            path = os.path.join(model, "points3D.txt")
        else:
            subprocess.run(["colmap", "model_converter", "--input_path", model, "--output_path", text,
                            "--output_type", "TXT"], check=True, stdout=subprocess.DEVNULL)
            path = os.path.join(text, "points3D.txt")
        points = {}
        with open(path) as f:
            for line in f:
                if line.startswith("#") or not line.strip():
                    continue
                fields = line.split()
                track = list(map(int, fields[8:]))
                points[int(fields[0])] = set(zip(track[::2], track[1::2]))
        return points


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = read_points(sys.argv[1]), read_points(sys.argv[2])
    for name, points in (("A", a), ("B", b)):
        lengths = collections.Counter(min(len(t), 6) for t in points.values())
        histogram = ", ".join(f"{k if k < 6 else '6+'}: {lengths[k]}" for k in sorted(lengths))
        print(f"{name}: {len(points)} points, {sum(map(len, points.values()))} observations, "
              f"{sum(1 for t in points.values() if len(t) >= 3)} seen in 3+ images; per track length {histogram}")
    point_of_a = {o: p for p, track in a.items() for o in track}
    point_of_b = {o: p for p, track in b.items() for o in track}
    merged = sum(max(0, len({point_of_a[o] for o in track if o in point_of_a}) - 1) for track in b.values())
    split = sum(max(0, len({point_of_b[o] for o in track if o in point_of_b}) - 1) for track in a.values())
    lost = sum(1 for track in a.values() if not any(o in point_of_b for o in track))
    new = sum(1 for track in b.values() if not any(o in point_of_a for o in track))
    print(f"B joins {merged} extra points of A into others and splits {split}; "
          f"A's points with no observation in B: {lost}; B's with none in A: {new}")


if __name__ == "__main__":
    main()
