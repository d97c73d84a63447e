#!/usr/bin/env bash
# Matching throughput on this machine by way of running: one process with 2 threads, 1 and 2
# MPI ranks with --num_threads 1 each, and one process with 2 threads and no feature cache
# (`--cache_mb 0`), for cgmatch_tiny (shipped weights) and eloftr_full (the parity weights).
# The job: every pair of the first N temple views (640x480), so each image is in N-1 pairs.
# Usage: scripts/benchmarks/bench_ranks.sh [OUT] [ROUNDS] [TINY_N] [FULL_N]   (rounds alternate the modes)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/ranks}
ROUNDS=${2:-1}
TINY_N=${3:-16}
FULL_N=${4:-12}
DATA=${CGMATCH_SHARED_DATA:-../shared/data}
IMAGES=$DATA/multiview/middlebury_templeSparseRing
PARITY=${CGMATCH_SHARED_PARITY:-../shared/parity}
CGMATCH=${CGMATCH:-$PWD/build/plugin/cgmatch}
# Unbound: rank 0 runs its network and the import in two threads.
MPIRUN=(mpirun --oversubscribe --allow-run-as-root --bind-to none)
mkdir -p "$OUT"
exhaustive() {
  ls "$IMAGES" | grep '\.png$' | head -n "$1" |
    awk '{ n[NR] = $0 } END { for (i = 1; i <= NR; ++i) for (j = i + 1; j <= NR; ++j) print n[i], n[j] }'
}
exhaustive "$TINY_N" > "$OUT/pairs_tiny.txt"
exhaustive "$FULL_N" > "$OUT/pairs_full.txt"
$CGMATCH version | grep kernels
run() {  # model, mode, launcher and flags...
  local model=$1 mode=$2 pairs="$OUT/pairs_$1.txt" db="$OUT/$1_$2.db" t0 t1 n
  shift 2
  n=$(wc -l < "$pairs")
  local weights=()
  [ "$model" = full ] && weights=(--config eloftr_full --weights "$PARITY/eloftr_full_random_weights.safetensors")
  rm -f "$db"
  t0=$(date +%s.%N)
  "$@" --database_path "$db" --image_path "$IMAGES" --pairs "$pairs" "${weights[@]}" > "$OUT/${model}_${mode}.log" 2>&1
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" -v n="$n" -v name="$model $mode" \
    'BEGIN { printf "%-26s %6.2f pairs/s %6.0f ms/pair (%d pairs, %.1f s)\n", name, n / (b - a), (b - a) / n * 1000, n, b - a }'
  rm -f "$db"
}
for round in $(seq "$ROUNDS"); do
  for model in tiny full; do
    run "$model" "1proc_2threads" "$CGMATCH" match --num_threads 2
    run "$model" "1rank_1thread" "${MPIRUN[@]}" -np 1 "$CGMATCH" match --num_threads 1
    run "$model" "2ranks_1thread" "${MPIRUN[@]}" -np 2 "$CGMATCH" match --num_threads 1
    run "$model" "1proc_2threads_nocache" "$CGMATCH" match --num_threads 2 --cache_mb 0
  done
done
