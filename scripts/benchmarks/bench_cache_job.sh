#!/usr/bin/env bash
# Per-pair wall time of an exhaustive matching job with and without the per-image feature
# cache (`--cache_mb 0`), for cgmatch_tiny (shipped weights) and eloftr_full (the parity
# weights): the first N images of fountain-P11, every pair, --resize_max 640, 2 threads.
# Usage: scripts/benchmarks/bench_cache_job.sh [OUT] [N] [ROUNDS]   (ONEDNN_MAX_CPU_ISA=AVX2 to cap the ISA)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/cache_job}
N=${2:-8}
ROUNDS=${3:-2}
DATA=${CGMATCH_SHARED_DATA:-../shared/data}
IMAGES=$DATA/multiview/strecha_fountain-P11/images
PARITY=${CGMATCH_SHARED_PARITY:-../shared/parity}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
mkdir -p "$OUT"
ls "$IMAGES" | head -n "$N" | awk '{ n[NR] = $0 } END { for (i = 1; i <= NR; ++i) for (j = i + 1; j <= NR; ++j) print n[i], n[j] }' \
  > "$OUT/pairs.txt"
PAIRS=$(wc -l < "$OUT/pairs.txt")
$CGMATCH version | grep kernels
run() {  # name, extra flags
  rm -f "$OUT/$1.db"
  local t0 t1
  t0=$(date +%s.%N)
  $CGMATCH match --image_path "$IMAGES" --pairs "$OUT/pairs.txt" --database_path "$OUT/$1.db" --resize_max 640 \
    --num_threads 2 "${@:2}" > "$OUT/$1.log" 2>&1
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" -v n="$PAIRS" -v name="$1" 'BEGIN { printf "%-14s %6.0f ms/pair (%d pairs, %.1f s)\n", name, (b - a) / n * 1000, n, b - a }'
}
FULL=(--config eloftr_full --weights "$PARITY/eloftr_full_random_weights.safetensors")
for round in $(seq "$ROUNDS"); do
  run tiny_cache
  run tiny_nocache --cache_mb 0
  run full_cache "${FULL[@]}"
  run full_nocache "${FULL[@]}" --cache_mb 0
done
