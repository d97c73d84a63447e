#!/bin/bash
# Every end-to-end check a candidate for the shipped weights must pass (docs/model_card.md,
# "Shipping a model"), each output kept in OUT: graf, the generated strong-viewpoint and mild
# homography sets, the rendered indoor pairs, fountain-P11 and temple relative pose over 10
# RANSAC orders, the sub-pixel warps, `cgmatch demo`, fountain held-out-view localization and
# temple SfM. The generated sets are made first when missing (seed 0, from the fountain
# images, which no training run uses).
#   scripts/benchmarks/candidate_checks.sh WEIGHTS OUT
set -euo pipefail
cd "$(dirname "$0")/../.."
W=$1; OUT=$2
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
DATA=${CGMATCH_SHARED_DATA:-../shared/data}
FOUNTAIN=$DATA/multiview/strecha_fountain-P11
TEMPLE=$DATA/multiview/middlebury_templeSparseRing
SETS=${SETS:-out/benchmark_sets}
mkdir -p "$OUT" "$SETS"
[ -f "$SETS/strong/homographies.txt" ] || $CGMATCH evaluate generate-homographies --photos "$FOUNTAIN/images" --output "$SETS/strong"
[ -f "$SETS/mild/homographies.txt" ] || $CGMATCH evaluate generate-homographies --photos "$FOUNTAIN/images" --output "$SETS/mild" --preset mild
[ -f "$SETS/indoor/pairs.txt" ] || $CGMATCH evaluate generate-indoor --photos "$FOUNTAIN/images" --output "$SETS/indoor"
run() { local name=$1; shift; echo "== $name"; "$@" > "$OUT/$name.txt" 2>&1; tail -n 1 "$OUT/$name.txt"; }
run graf $CGMATCH evaluate homography --dataset "$DATA/homography/oxford_graf" --weights "$W"
run strong $CGMATCH evaluate homography --dataset "$SETS/strong" --weights "$W"
run mild $CGMATCH evaluate homography --dataset "$SETS/mild" --weights "$W"
run indoor $CGMATCH evaluate pairs --model_path "$SETS/indoor/model" --image_path "$SETS/indoor/images" --pairs "$SETS/indoor/pairs.txt" --weights "$W"
run warps $CGMATCH evaluate warps --image "$DATA/homography/oxford_graf/img1.png" --weights "$W"
run fountain_pairs $CGMATCH evaluate pairs --model_path "$FOUNTAIN/colmap_gt_model" --image_path "$FOUNTAIN/images" --ransac_repeats 10 --weights "$W"
run temple_pairs $CGMATCH evaluate pairs --model_path "$TEMPLE/colmap_gt_model" --image_path "$TEMPLE" --ransac_repeats 10 --rotations 0,180 --weights "$W"
run demo $CGMATCH demo --output_path "$OUT/demo_run" --weights "$W"
run fountain_localization bash scripts/benchmarks/fountain_localization.sh "$OUT/fountain_run" --weights "$W"
run temple_sfm bash scripts/benchmarks/temple_sfm.sh "$OUT/temple_run" --num_threads 1 --rotations 0,180 --match_threshold 0.5 --weights "$W"
