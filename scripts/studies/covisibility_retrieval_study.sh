#!/usr/bin/env bash
# Pairs for localization from the co-visibility score (`cgmatch pairs from-covisibility`)
# against split-model's pairs by camera distance, on held-back views: fountain-P11 (0002,
# 0005, 0008 of 11) and the temple ring (templeSR0003, 0007, 0011, 0015 of 16). Each scene's
# map is triangulated from the other views with their GT poses; each query is paired with its
# K best database images both ways (K=3 by default), localized and evaluated Aachen-style.
# Recall of the GT neighbours: scripts/benchmarks/covisibility_eval.py --retrieval against the shared
# SIFT points of scripts/benchmarks/covisibility_study.sh's reference model (run it first, same OUT root).
# Usage: [K=3] [SCENES="fountain temple"] scripts/studies/covisibility_retrieval_study.sh [STUDY_OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
STUDY=${1:-out/covisibility_study}
K=${K:-3}
SCENES=${SCENES:-fountain temple}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
SHARED=${CGMATCH_SHARED_DATA:-../shared/data}
for scene in $SCENES; do
  case $scene in
    fountain) DATA=$SHARED/multiview/strecha_fountain-P11; IMAGES=$DATA/images; QUERIES=0002.jpg,0005.jpg,0008.jpg
      FLAGS=() ;;
    temple) DATA=$SHARED/multiview/middlebury_templeSparseRing; IMAGES=$DATA
      QUERIES=templeSR0003.png,templeSR0007.png,templeSR0011.png,templeSR0015.png; FLAGS=(--rotations 0,180) ;;
  esac
  dir=$STUDY/$scene/retrieval
  rm -rf "$dir" && mkdir -p "$dir"
  $CGMATCH split-model --model_path "$DATA/colmap_gt_model" --query_names "$QUERIES" --output_path "$dir"
  $CGMATCH database create --database_path "$dir/database.db" --reference_path "$dir/reference"
  $CGMATCH pairs exhaustive --database_path "$dir/database.db" --output_path "$dir/pairs.txt"
  $CGMATCH match --image_path "$IMAGES" --pairs "$dir/pairs.txt" --database_path "$dir/database.db" "${FLAGS[@]}" \
    > "$dir/match.txt"
  $CGMATCH verify --database_path "$dir/database.db" --reference_path "$dir/reference" > "$dir/verify.txt"
  $CGMATCH triangulate --database_path "$dir/database.db" --reference_path "$dir/reference" --image_path "$IMAGES" \
    --output_path "$dir/map" > "$dir/triangulate.txt"
  awk -v k="$K" '{ if (++n[$1] <= k) print }' "$dir/pairs_loc.txt" > "$dir/pairs_distance.txt"
  /usr/bin/time -v $CGMATCH pairs from-covisibility --image_path "$IMAGES" --queries "$dir/queries_with_intrinsics.txt" \
    --database_path "$dir/database.db" --num_matched "$K" --output_path "$dir/pairs_covisibility.txt" "${FLAGS[@]}" \
    > "$dir/from_covisibility.txt" 2> "$dir/from_covisibility_time.txt"
  for pairs in distance covisibility; do
    $CGMATCH localize --reference_path "$dir/map" --queries "$dir/queries_with_intrinsics.txt" \
      --pairs "$dir/pairs_$pairs.txt" --image_path "$IMAGES" --output_path "$dir/poses_$pairs.txt" "${FLAGS[@]}" \
      > "$dir/localize_$pairs.txt"
    $CGMATCH evaluate localization --poses "$dir/poses_$pairs.txt" --gt "$DATA/colmap_gt_model" \
      --queries "$dir/queries_with_intrinsics.txt" > "$dir/evaluate_$pairs.txt"
    echo "== $scene, pairs by $pairs (K=$K)"
    /usr/bin/python3 scripts/benchmarks/covisibility_eval.py "$STUDY/$scene/gt_model" --retrieval "$dir/pairs_$pairs.txt" --k "$K"
    cat "$dir/evaluate_$pairs.txt"
  done
done
