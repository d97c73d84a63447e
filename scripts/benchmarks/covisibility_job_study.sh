#!/usr/bin/env bash
# The temple ring (all 120 pairs) matched and mapped three ways, each timed:
#   tuned:     the scene-specific settings that keep chance pairs out without pruning
#              (--match_threshold 0.5, verify --min_num_inliers 30, map --abs_pose_min_num_inliers 15),
#              as scripts/benchmarks/refine_keypoints_study.sh;
#   pruned:    `match --min_covisibility T` (T=0.05 by default), COLMAP's default verification and mapping;
#   top_k:     `match --keep_top_k K` (K=4 by default: each image's 4 best-scored pairs), COLMAP's defaults;
#   defaults:  neither: the default threshold, COLMAP's default verification and mapping.
# Each model is compared with the GT (`cgmatch evaluate model`).
# Usage: [T=0.05] [K=4] scripts/benchmarks/covisibility_job_study.sh [OUT] [VARIANTS]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/covisibility_job}
VARIANTS=${2:-tuned pruned defaults}
T=${T:-0.05}
K=${K:-4}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
THREADS=${THREADS:-2}
DATA=${CGMATCH_SHARED_DATA:-../shared/data}/multiview/middlebury_templeSparseRing
GT=$DATA/colmap_gt_model
mkdir -p "$OUT"
if [ ! -f "$OUT/base.db" ]; then
  $CGMATCH database create --database_path "$OUT/base.db.tmp" --reference_path "$GT"
  mv "$OUT/base.db.tmp" "$OUT/base.db"
fi
[ -f "$OUT/pairs.txt" ] || $CGMATCH pairs exhaustive --database_path "$OUT/base.db" --output_path "$OUT/pairs.txt"
for variant in $VARIANTS; do
  case $variant in
    pruned) dir=$OUT/pruned_$T ;;
    top_k) dir=$OUT/top_k_$K ;;
    *) dir=$OUT/$variant ;;
  esac
  rm -rf "$dir" && mkdir -p "$dir"
  cp "$OUT/base.db" "$dir/database.db"
  match=(--rotations 0,180)
  verify=()
  map=()
  case $variant in
    tuned) match+=(--match_threshold 0.5); verify=(--min_num_inliers 30); map=(--abs_pose_min_num_inliers 15) ;;
    pruned) match+=(--min_covisibility "$T") ;;
    top_k) match+=(--keep_top_k "$K") ;;
  esac
  /usr/bin/time -v $CGMATCH match --database_path "$dir/database.db" --image_path "$DATA" --pairs "$OUT/pairs.txt" \
    --num_threads "$THREADS" "${match[@]}" > "$dir/match.txt" 2> "$dir/match_time.txt"
  $CGMATCH verify --database_path "$dir/database.db" "${verify[@]}" > "$dir/verify.txt"
  $CGMATCH map --database_path "$dir/database.db" --image_path "$DATA" --output_path "$dir/sparse" --min_model_size 3 \
    --refine_intrinsics 0 "${map[@]}" > "$dir/map.txt"
  for model in "$dir"/sparse/*/; do
    $CGMATCH evaluate model --model_path "$model" --gt "$GT" >> "$dir/evaluate_model.txt"
  done
  echo "== $variant: $(grep -h 'Elapsed' "$dir/match_time.txt")"
  cat "$dir/match.txt" "$dir/verify.txt" "$dir/map.txt" "$dir/evaluate_model.txt"
done
