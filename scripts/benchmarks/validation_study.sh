#!/bin/bash
# The validation signal against the benchmarks it should predict: every checkpoint kept in a
# run folder (step_N.safetensors) and the initial weights, each on the held-out validation set
# (strong homographies from photos the run did not train on) and on the benchmarks, all with
# --refinement none --scale_search 1 (the checkpoints' own setting: the network alone). Prints one CSV row per checkpoint.
#   [STEPS="125 250"] scripts/benchmarks/validation_study.sh RUN INIT_WEIGHTS VALIDATION_SET [BENCHMARK_SET...]
# STEPS: only these checkpoints (default: every step_N.safetensors of the run).
set -euo pipefail
run=$1; init=$2; validation=$3; shift 3
cgmatch=${CGMATCH:-build/plugin/cgmatch}
mma3() {  # MMA@3 and corner AUC@3 of `evaluate homography`.
  "$cgmatch" evaluate homography --dataset "$1" --weights "$2" --refinement none --scale_search 1 2>/dev/null |
    awk '/^mean/ {print $5 "," $13}'
}
header="step,weights,validation_mma3,validation_auc3"
for b in "$@"; do header="$header,$(basename "$b")_mma3,$(basename "$b")_auc3"; done
echo "$header"
if [ -n "${STEPS:-}" ]; then
  checkpoints=$(for s in $STEPS; do echo "$run/step_$s.safetensors"; done)
else
  checkpoints=$(ls "$run"/step_*.safetensors | sort -t_ -k2 -n)
fi
for w in "$init" $checkpoints; do
  step=0
  case "$w" in *step_*) step=$(basename "$w" .safetensors | cut -d_ -f2) ;; esac
  row="$step,$(basename "$w"),$(mma3 "$validation" "$w")"
  for b in "$@"; do row="$row,$(mma3 "$b" "$w")"; done
  echo "$row"
done
