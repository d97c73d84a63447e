#!/usr/bin/env python3
"""Recall of retrieval pairs against the ground-truth partners of a mixed collection.

A collection image's GT partners are the images of its own scene sharing at least
--min_shared points of the scene's reference model (COLMAP's SIFT triangulated with the GT
poses, scripts/benchmarks/retrieval_benchmark.sh); a scene given with --all_pairs (a planar homography
sequence) has every other image of the scene as partner. Images of other scenes and the
distractors are never partners. For each K: recall@K = the mean over images with partners of
|top-K retrieved & partners| / min(K, |partners|) (1.0 is reachable at every K), hit@K = the
share of those images with a partner among their top K, and wrong@K = the share of retrieved
images that come from another scene or the distractors.

Usage: retrieval_eval.py --scene NAME=MODEL_TXT_DIR ... [--all_pairs NAME ...] PAIRS [PAIRS...]
Names in the pairs are "scene/image"; the model's image names are the image's own name.
"""
import argparse
import collections
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from covisibility_eval import read_model as shared_points  # noqa: E402  (pairs -> shared SIFT points)


def partners(args):
    truth = collections.defaultdict(set)
    for spec in args.scene:
        scene, model = spec.split("=", 1)
        for (a, b), n in shared_points(model).items():
            if n >= args.min_shared:
                truth[f"{scene}/{a}"].add(f"{scene}/{b}")
                truth[f"{scene}/{b}"].add(f"{scene}/{a}")
    return truth


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("pairs", nargs="+")
    parser.add_argument("--scene", action="append", default=[])
    parser.add_argument("--all_pairs", action="append", default=[], help="scene=image1,image2,...")
    parser.add_argument("--min_shared", type=int, default=20)
    parser.add_argument("--k", default="5,10,20")
    args = parser.parse_args()
    truth = partners(args)
    for spec in args.all_pairs:
        scene, images = spec.split("=", 1)
        names = [f"{scene}/{i}" for i in images.split(",")]
        for a in names:
            truth[a] |= set(names) - {a}
    ks = [int(k) for k in args.k.split(",")]
    per_scene = []

    def by_scene(queries):
        groups = collections.defaultdict(list)
        for q in queries:
            groups[q.split("/", 1)[0]].append(q)
        return groups

    print("| pairs | images | " + " | ".join(f"recall@{k} | hit@{k} | wrong@{k}" for k in ks) + " |")
    for path in args.pairs:
        retrieved = collections.defaultdict(list)
        with open(path) as f:
            for line in f:
                if line.strip():
                    q, d = line.split()[:2]
                    retrieved[q].append(d)
        row = []
        queries = sorted(q for q in truth if truth[q])
        for k in ks:
            recall = [len(set(retrieved[q][:k]) & truth[q]) / min(k, len(truth[q])) for q in queries]
            hit = [any(d in truth[q] for d in retrieved[q][:k]) for q in queries]
            scene = lambda n: n.split("/", 1)[0]
            wrong = [scene(d) != scene(q) for q in queries for d in retrieved[q][:k]]
            row.append(f"{sum(recall) / len(recall):.3f} | {sum(hit) / len(hit):.3f} | "
                       f"{sum(wrong) / max(1, len(wrong)):.3f}")
        print(f"| {os.path.basename(path)} | {len(queries)} | " + " | ".join(row) + " |")
        per_scene.append((os.path.basename(path), {
            s: sum(len(set(retrieved[q][:10]) & truth[q]) / min(10, len(truth[q])) for q in qs) / len(qs)
            for s, qs in sorted(by_scene(queries).items())}))
    print()
    scenes = sorted(per_scene[0][1]) if per_scene else []
    print("| recall@10 by scene | " + " | ".join(scenes) + " |")
    for name, values in per_scene:
        print(f"| {name} | " + " | ".join(f"{values[s]:.3f}" for s in scenes) + " |")


if __name__ == "__main__":
    main()
