#!/usr/bin/env bash
# Side-by-side speed and memory of the official ELoFTR (Debian's PyTorch) and cgmatch's C++
# implementation on the same machine, same weights (shared/parity, full config), same images
# (the parity pair), threshold 0 so that both produce the same matches.
# Usage: scripts/benchmarks/bench_vs_official.sh OFFICIAL_SRC_PARENT [THREADS] [SIZES]
#   OFFICIAL_SRC_PARENT: a folder holding the official repository's src/ (zju3dv/EfficientLoFTR).
set -euo pipefail
cd "$(dirname "$0")/../.."
OFFICIAL=$1
THREADS=${2:-2}
SIZES=${3:-640x480,832x832}
PARITY=${CGMATCH_SHARED_PARITY:-../shared/parity}
PHOTOS=${CGMATCH_SHARED_DATA:-../shared/data}/train_photos/skimage_photos
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
for size in ${SIZES//,/ }; do
  /usr/bin/python3 scripts/benchmarks/bench_official_eloftr.py "$OFFICIAL" "$PARITY/eloftr_full_random_weights.safetensors" \
    "$PARITY/eloftr_full_640x480_reference.safetensors" --sizes "$size" --threads "$THREADS" 2>/dev/null
  $CGMATCH bench --config eloftr_full --weights "$PARITY/eloftr_full_random_weights.safetensors" --match_threshold 0 \
    --num_threads "$THREADS" --sizes "$size" --image0 "$PHOTOS/motorcycle_left.png" \
    --image1 "$PHOTOS/motorcycle_right.png" | grep -v -e "^bench:" -e "^size" | sed "s/^/cgmatch  /"
done
