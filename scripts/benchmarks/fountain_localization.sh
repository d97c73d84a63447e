#!/usr/bin/env bash
# Held-out-view localization on strecha fountain-P11 (README "Localization"): 3 of the 11
# views become queries; the map is triangulated from the other 8 with their GT poses
# (network matches -> quantized database -> known-pose verification -> COLMAP point
# triangulator); the 3 queries are localized against it and evaluated Aachen-style.
# Usage: scripts/benchmarks/fountain_localization.sh [OUT] [extra matcher flags, e.g. --weights W]
# FOUNTAIN_QUICK=1 (the test suite's setting) matches each map image with its next two
# only and each query with its three nearest map images: 22 pairs instead of 52.
# QUANTIZATION=centroid quantizes with cgmatch's centroid rule instead of hloc's; REFINE=1 adds
# --refine_keypoints (sub-pixel keypoints for the map's tracks), REFINE_EPIPOLAR_PX=X its
# --refine_epipolar_px X.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/fountain}
shift || true
DATA=${CGMATCH_SHARED_DATA:-../shared/data}/multiview/strecha_fountain-P11
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
rm -rf "$OUT" && mkdir -p "$OUT"
set -x
$CGMATCH split-model --model_path "$DATA/colmap_gt_model" --query_names 0002.jpg,0005.jpg,0008.jpg \
  --output_path "$OUT"
$CGMATCH database create --database_path "$OUT/database.db" --reference_path "$OUT/reference"
if [ "${FOUNTAIN_QUICK:-0}" = 1 ]; then
  $CGMATCH pairs sequential --window 2 --database_path "$OUT/database.db" --output_path "$OUT/pairs.txt"
  awk '{ if (++n[$1] <= 3) print }' "$OUT/pairs_loc.txt" > "$OUT/pairs_loc_top3.txt"
  mv "$OUT/pairs_loc_top3.txt" "$OUT/pairs_loc.txt"
else
  $CGMATCH pairs exhaustive --database_path "$OUT/database.db" --output_path "$OUT/pairs.txt"
fi
$CGMATCH match --image_path "$DATA/images" --pairs "$OUT/pairs.txt" --database_path "$OUT/database.db" \
  --quantization "${QUANTIZATION:-hloc}" $([ "${REFINE:-0}" = 1 ] && echo --refine_keypoints) \
  $([ -n "${REFINE_EPIPOLAR_PX:-}" ] && echo --refine_epipolar_px "$REFINE_EPIPOLAR_PX") "$@"
$CGMATCH verify --database_path "$OUT/database.db" --reference_path "$OUT/reference"
$CGMATCH triangulate --database_path "$OUT/database.db" --reference_path "$OUT/reference" \
  --image_path "$DATA/images" --output_path "$OUT/map"
$CGMATCH localize --reference_path "$OUT/map" --queries "$OUT/queries_with_intrinsics.txt" \
  --pairs "$OUT/pairs_loc.txt" --image_path "$DATA/images" --output_path "$OUT/poses.txt" "$@"
$CGMATCH evaluate localization --poses "$OUT/poses.txt" --gt "$DATA/colmap_gt_model" \
  --queries "$OUT/queries_with_intrinsics.txt"
