#!/usr/bin/env bash
set -euo pipefail
# Usage: scripts/benchmarks/bench_winograd_rounds.sh OFFICIAL_SRC_PARENT
# 3 rounds; per round and oneDNN ISA cap: the official code, then cgmatch with each Winograd
# choice (CGMATCH_WINOGRAD= f2x3, the default; onednn; 0). The figures in docs/speed.md, "Winograd".
cd "$(dirname "$0")/../.."
PHOTOS=../shared/data/train_photos/skimage_photos
for r in 1 2 3; do for isa in AVX2 AVX512_CORE; do
  export ONEDNN_MAX_CPU_ISA=$isa DNNL_MAX_CPU_ISA=$isa
  echo "== round $r, ONEDNN_MAX_CPU_ISA=$isa"
  /usr/bin/python3 scripts/benchmarks/bench_official_eloftr.py "$1" ../shared/parity/eloftr_full_random_weights.safetensors ../shared/parity/eloftr_full_640x480_reference.safetensors --sizes 640x480 --threads 2 2>/dev/null | sed 's/^/official /'
  for w in f2x3 onednn 0; do
    CGMATCH_WINOGRAD=$w build/plugin/cgmatch bench --config eloftr_full --weights ../shared/parity/eloftr_full_random_weights.safetensors --match_threshold 0 --num_threads 2 --sizes 640x480 --image0 $PHOTOS/motorcycle_left.png --image1 $PHOTOS/motorcycle_right.png | grep -v -e "^bench:" -e "^size" | sed "s/^/cgmatch CGMATCH_WINOGRAD=$w /"
  done
done; done
