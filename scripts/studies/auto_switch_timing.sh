#!/usr/bin/env bash
# `reconstruct --pairs auto`'s switch, timed end to end on a real collection above it: the
# Strecha scenes of ../shared/data (fountain-P11, entry-P10, castle-P19: 40 images at
# 3072x2048) and the first N_TEMPLE temple views (640x480), in one folder, reconstructed twice
# with every default: once as `--pairs auto` pairs it at this size (retrieval, above
# --auto_retrieval_above), once with the switch moved above the collection (the co-visibility
# pre-pass). Prints each run's pairs, stage times and models (a mixed folder breaks into
# several; each is printed).
# Usage: scripts/studies/auto_switch_timing.sh [OUT]   (N_TEMPLE=10: 50 images)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/auto_switch_timing}
DATA=$(realpath "${CGMATCH_SHARED_DATA:-../shared/data}")/multiview
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
N_TEMPLE=${N_TEMPLE:-10}
rm -rf "$OUT" && mkdir -p "$OUT/images"
for scene in strecha_fountain-P11 strecha_entry-P10 strecha_castle-P19; do
  mkdir -p "$OUT/images/$scene"
  for f in "$DATA/$scene"/images/*.jpg; do cp "$f" "$OUT/images/$scene/"; done
done
mkdir -p "$OUT/images/temple"
for f in $(ls "$DATA"/middlebury_templeSparseRing/*.png | head -n "$N_TEMPLE"); do cp "$f" "$OUT/images/temple/"; done
n=$(find "$OUT/images" -type f | wc -l)
echo "collection: $n images"
for run in "retrieval:" "prepass:--auto_retrieval_above $n"; do
  name=${run%%:*}
  start=$(date +%s)
  # shellcheck disable=SC2086  # the extra flags are words
  $CGMATCH reconstruct --image_path "$OUT/images" --output_path "$OUT/$name" ${run#*:} >"$OUT/$name.log" 2>&1 ||
    tail -3 "$OUT/$name.log"
  echo "######## $name: $(( $(date +%s) - start )) s"
  grep -E "^(images|model|the collection|time)" "$OUT/$name.log" || true
done
