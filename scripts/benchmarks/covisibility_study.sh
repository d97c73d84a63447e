#!/usr/bin/env bash
# The co-visibility score against the ground-truth overlap of fountain-P11 and the temple ring
# (all pairs of each): the reference overlap of a pair is the number of 3D points both images
# observe in COLMAP's SIFT triangulated with the GT poses (as MegaDepth's overlap and hloc's
# pairs_from_covisibility count them; a track joins views SIFT cannot match directly).
# Then every pair's score (`cgmatch pairs prune --scores_output`) and
# scripts/benchmarks/covisibility_eval.py's precision/recall of each candidate statistic.
# Usage: [SCENES="temple fountain"] [PRUNE_FLAGS="--rotations 0,180"] scripts/benchmarks/covisibility_study.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/covisibility_study}
SCENES=${SCENES:-temple fountain}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
THREADS=${THREADS:-2}
SHARED=${CGMATCH_SHARED_DATA:-../shared/data}
mkdir -p "$OUT"
for scene in $SCENES; do
  case $scene in
    temple) DATA=$SHARED/multiview/middlebury_templeSparseRing; GT=$DATA/colmap_gt_model; IMAGES=$DATA ;;
    fountain) DATA=$SHARED/multiview/strecha_fountain-P11; GT=$DATA/colmap_gt_model; IMAGES=$DATA/images ;;
  esac
  dir=$OUT/$scene
  mkdir -p "$dir"
  if [ ! -f "$dir/base.db" ]; then
    $CGMATCH database create --database_path "$dir/base.db.tmp" --reference_path "$GT"
    mv "$dir/base.db.tmp" "$dir/base.db"
  fi
  [ -f "$dir/pairs.txt" ] || $CGMATCH pairs exhaustive --database_path "$dir/base.db" --output_path "$dir/pairs.txt"
  if [ ! -f "$dir/gt_model/points3D.txt" ]; then
    cp "$dir/base.db" "$dir/sift.db"
    colmap feature_extractor --database_path "$dir/sift.db" --image_path "$IMAGES" \
      --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads "$THREADS" > "$dir/sift.log" 2>&1
    colmap exhaustive_matcher --database_path "$dir/sift.db" --SiftMatching.use_gpu 0 \
      --SiftMatching.num_threads "$THREADS" >> "$dir/sift.log" 2>&1
    $CGMATCH verify --database_path "$dir/sift.db" --reference_path "$GT" > "$dir/verify.txt"
    rm -rf "$dir/gt_model" && mkdir -p "$dir/gt_model.bin"
    $CGMATCH triangulate --database_path "$dir/sift.db" --reference_path "$GT" --image_path "$IMAGES" \
      --output_path "$dir/gt_model.bin" > "$dir/triangulate.txt"
    mkdir -p "$dir/gt_model"
    colmap model_converter --input_path "$dir/gt_model.bin" --output_path "$dir/gt_model" --output_type TXT \
      >> "$dir/sift.log" 2>&1
  fi
  /usr/bin/time -v $CGMATCH pairs prune --image_path "$IMAGES" --pairs "$dir/pairs.txt" --output_path "$dir/kept.txt" \
    --scores_output "$dir/scores.txt" --num_threads "$THREADS" ${PRUNE_FLAGS:-} > "$dir/prune.txt" 2> "$dir/prune_time.txt"
  /usr/bin/python3 scripts/benchmarks/covisibility_eval.py "$dir/gt_model" "$dir/scores.txt" | tee "$dir/eval.txt"
done
