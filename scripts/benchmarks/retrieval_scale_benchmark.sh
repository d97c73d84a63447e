#!/usr/bin/env bash
# The cost of `pairs retrieval` at collection sizes (default 1000, 3000, 10000 images): a
# generated collection (scripts/benchmarks/generate_collection.py: 320x240 views of the training photos),
# every image both a database image and a query (SfM's case: N x N similarities). Each size runs
# twice: from an empty store (descriptors, codebook, index, search) and again with the stored
# descriptors (index load and search alone). Prints the figures of each run: ms per descriptor,
# codebook, search per query, wall time, peak RSS, store size.
# Usage: [SIZES="1000 3000 10000"] [DESCRIPTOR=vlad] scripts/benchmarks/retrieval_scale_benchmark.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=$(mkdir -p "${1:-out/retrieval_scale}" && cd "${1:-out/retrieval_scale}" && pwd)
CGMATCH=$(realpath "${CGMATCH:-build/plugin/cgmatch}")
SIZES=${SIZES:-1000 3000 10000}
DESCRIPTOR=${DESCRIPTOR:-vlad}
THREADS=${THREADS:-2}
SHARED=$(realpath "${CGMATCH_SHARED_DATA:-../shared/data}")
largest=$(printf '%s\n' $SIZES | sort -n | tail -1)
/usr/bin/python3 scripts/benchmarks/generate_collection.py --photos "$SHARED/train_photos" --output_path "$OUT/images" \
  --num_images "$largest"
(cd "$OUT/images" && find . -name '*.jpg' ! -name '*.tmp.jpg' | sed 's|^\./||' | sort) > "$OUT/all.txt"
grep -q . "$OUT/all.txt"
echo "| images | run | ms per descriptor | codebook ms | search ms per query | wall s | peak RSS MB | store MB |"
for n in $SIZES; do
  head -n "$n" "$OUT/all.txt" > "$OUT/list_$n.txt"
  rm -f "$OUT/descriptors_$n.db"*
  for run in build reuse; do
    log=$OUT/run_${n}_$run.log
    /usr/bin/time -f "%e %M" -o "$log.time" "$CGMATCH" pairs retrieval --image_path "$OUT/images" --db_list "$OUT/list_$n.txt" \
      --query_list "$OUT/list_$n.txt" --num_matched 20 --descriptor "$DESCRIPTOR" --descriptors_path "$OUT/descriptors_$n.db" \
      --num_threads "$THREADS" --output_path "$OUT/pairs_$n.txt" > "$log" 2>&1
    # "computed N (X ms per image), reused M; codebook C ms; search S ms per query"
    figures=$(grep '^computed' "$log" | sed -E 's/computed [0-9]+ \(([0-9.]+) ms per image\), reused [0-9]+; codebook ([0-9.]+) ms; search ([0-9.]+) ms per query/\1 \2 \3/')
    read -r per_image codebook search <<< "$figures"
    read -r wall rss_kb < "$log.time"
    store=$(du -m "$OUT/descriptors_$n.db" | cut -f1)
    echo "| $n | $run | $per_image | $codebook | $search | $wall | $((rss_kb / 1024)) | $store |"
  done
done
