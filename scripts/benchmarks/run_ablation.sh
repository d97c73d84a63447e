#!/usr/bin/env bash
# The ablation of README "Training" (the paper's Table 3 at our scale): cgmatch_tiny trained
# three ways from the same seed, data and steps -- plain ELoFTR attention, CGA without the
# co-visibility loss L_m, CGA with it -- then each evaluated on graf. Resumable: rerunning
# continues each run from its checkpoint. Usage: scripts/benchmarks/run_ablation.sh [RUNS_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
RUNS=${1:-runs/ablation}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
GRAF=${CGMATCH_SHARED_DATA:-../shared/data}/homography/oxford_graf
for name in eloftr cga_no_lm cga_lm; do
  resume=""
  [ -f "$RUNS/$name/checkpoint.pt" ] && resume="--resume"
  [ -f "$RUNS/$name/final.safetensors" ] || \
    $CGMATCH train --config matcher/training/configs/experiments/ablation_$name.json --output_path "$RUNS/$name" $resume
done
for name in eloftr cga_no_lm cga_lm; do
  echo "== $name"
  $CGMATCH evaluate homography --dataset "$GRAF" --weights "$RUNS/$name/final.safetensors" --num_threads 1 | tail -1
  grep ',val,' "$RUNS/$name/log.csv" | tail -16 | awk -F, '{l+=$4; p+=$9; r+=$10; n++} END {printf "validation (last): loss %.3f precision %.3f recall %.3f\n", l/n, p/n, r/n}'
done
