#!/usr/bin/env bash
# cgmatch's own cost on a large job: `cgmatch bench-job` (a synthetic covisibility job, each
# image in 20 pairs, 2,000 raw matches per pair, shuffled pairs file, a stand-in for the
# network) at each size, in one process and on 2 MPI ranks: time, peak RSS of the writer,
# database size and the most pairs held staged.
# Usage: scripts/benchmarks/bench_large_job.sh [OUT] [IMAGES...]   (default: 200 2000 20000 images,
# about 2k, 20k and 200k pairs); BENCH_FLAGS adds bench-job flags (e.g. --refine_keypoints).
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/large_job}
shift || true
SIZES=("$@")
((${#SIZES[@]})) || SIZES=(200 2000 20000)
CGMATCH=${CGMATCH:-$PWD/build/plugin/cgmatch}
RANKS=${RANKS:-"1 2"}
mkdir -p "$OUT"
for ranks in $RANKS; do
  for n in "${SIZES[@]}"; do
    db="$OUT/job_${n}_${ranks}.db"
    rm -f "$db"
    if [ "$ranks" = 1 ]; then
      launch=()
    else
      launch=(mpirun --oversubscribe --allow-run-as-root --bind-to none -np "$ranks")
    fi
    echo "== $n images, $ranks rank(s)"
    "${launch[@]}" "$CGMATCH" bench-job --database_path "$db" --num_images "$n" ${BENCH_FLAGS:-} 2>&1 | grep -v '^matching'
    rm -f "$db"
  done
done
