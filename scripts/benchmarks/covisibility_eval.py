#!/usr/bin/env python3
"""Precision and recall of co-visibility statistics against a reference model's shared points.

Usage: covisibility_eval.py MODEL_TXT_DIR SCORES [--min_shared N]
       covisibility_eval.py MODEL_TXT_DIR --retrieval PAIRS [--k K] [--min_shared N]
MODEL_TXT_DIR: a COLMAP text model (images.txt, points3D.txt) of the scene; a pair overlaps
when both images observe at least N of its points (default 20). SCORES: `cgmatch pairs prune
--scores_output`. Prints, per statistic, the average precision and the ROC AUC over all pairs, the Spearman
correlation with the number of shared points,
and the precision and recall at the thresholds that keep 100 %, 95 % and 90 % of the overlapping pairs.
With --retrieval: for each query of a localization pairs file (query, database image; K per
query), the share of its K database images that are among the K sharing the most points with
it (recall@K of the ground truth's neighbours), and the share that overlap it at all.
"""
import argparse
import collections
import itertools
import os


def read_model(folder):
    names = {}
    with open(os.path.join(folder, "images.txt")) as f:
        lines = [l for l in f if not l.startswith("#")]
    for line in lines[0::2]:
        fields = line.split()
        if fields:
            names[int(fields[0])] = fields[9]
    shared = collections.Counter()
    with open(os.path.join(folder, "points3D.txt")) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            track = line.split()[8:]
            seen = sorted({names[int(i)] for i in track[0::2]})
            for a, b in itertools.combinations(seen, 2):
                shared[(a, b)] += 1
    return shared


def read_scores(path):
    rows = []
    with open(path) as f:
        header = None
        for line in f:
            if line.startswith("#"):
                header = line[1:].split()
                continue
            fields = line.split()
            rows.append((tuple(sorted(fields[:2])), dict(zip(header[2:], map(float, fields[2:])))))
    return rows


def average_precision(scored):
    """scored: (score, label) pairs. The mean precision at each positive, best score first."""
    ranked = sorted(scored, key=lambda s: -s[0])
    hits, total, ap = 0, sum(l for _, l in ranked), 0.0
    for k, (_, label) in enumerate(ranked, 1):
        if label:
            hits += 1
            ap += hits / k
    return ap / total if total else float("nan")


def roc_auc(scored):
    pos = [s for s, l in scored if l]
    neg = [s for s, l in scored if not l]
    if not pos or not neg:
        return float("nan")
    wins = sum((p > n) + 0.5 * (p == n) for p in pos for n in neg)
    return wins / (len(pos) * len(neg))


def spearman(xs, ys):
    def ranks(v):
        order = sorted(range(len(v)), key=lambda i: v[i])
        r = [0.0] * len(v)
        for k, i in enumerate(order):
            r[i] = k
        return r
    rx, ry = ranks(xs), ranks(ys)
    mx, my = sum(rx) / len(rx), sum(ry) / len(ry)
    cov = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    return cov / (sum((a - mx) ** 2 for a in rx) * sum((b - my) ** 2 for b in ry)) ** 0.5


def at_recall(scored, recall):
    pos = sorted((s for s, l in scored if l), reverse=True)
    if not pos:
        return float("nan"), float("nan"), 0
    threshold = pos[max(0, int(round(recall * len(pos))) - 1)]
    kept = [(s, l) for s, l in scored if s >= threshold]
    precision = sum(l for _, l in kept) / len(kept)
    return threshold, precision, len(kept)


def retrieval(shared, pairs_path, k, min_shared):
    retrieved = collections.defaultdict(list)
    with open(pairs_path) as f:
        for line in f:
            if line.strip():
                q, d = line.split()[:2]
                retrieved[q].append(d)
    queries = set(retrieved)
    names = {n for pair in shared for n in pair}
    database = sorted(names - queries)
    recalls, overlaps = [], []
    for q, found in sorted(retrieved.items()):
        counts = {d: shared.get(tuple(sorted((q, d))), 0) for d in database}
        truth = sorted(database, key=lambda d: (-counts[d], d))[:k]
        recalls.append(len(set(found[:k]) & set(truth)) / k)
        overlaps.append(sum(counts[d] >= min_shared for d in found[:k]) / k)
        print(f"{q}: retrieved {found[:k]}, GT top {k} {truth}")
    print(f"recall@{k} of the GT neighbours {sum(recalls) / len(recalls):.3f}, "
          f"retrieved images overlapping (>= {min_shared} shared points) {sum(overlaps) / len(overlaps):.3f}")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("model")
    parser.add_argument("scores", nargs="?")
    parser.add_argument("--min_shared", type=int, default=20)
    parser.add_argument("--retrieval")
    parser.add_argument("--k", type=int, default=3)
    args = parser.parse_args()
    shared = read_model(args.model)
    if args.retrieval:
        return retrieval(shared, args.retrieval, args.k, args.min_shared)
    rows = read_scores(args.scores)
    labels = [shared.get(pair, 0) >= args.min_shared for pair, _ in rows]
    print(f"pairs {len(rows)}, overlapping (>= {args.min_shared} shared SIFT points) {sum(labels)}")
    for stat in rows[0][1]:
        scored = [(values[stat], label) for (_, values), label in zip(rows, labels)]
        rho = spearman([values[stat] for _, values in rows], [shared.get(pair, 0) for pair, _ in rows])
        parts = [f"{stat:10s} AP {average_precision(scored):.3f}  ROC AUC {roc_auc(scored):.3f}  Spearman {rho:.3f}"]
        for recall in (1.0, 0.95, 0.9):
            t, p, n = at_recall(scored, recall)
            parts.append(f"recall {recall:.2f}: threshold {t:.4f} precision {p:.3f} ({n} pairs kept)")
        print("  ".join(parts))


if __name__ == "__main__":
    main()
