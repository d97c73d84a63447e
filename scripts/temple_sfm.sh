#!/usr/bin/env bash
# SfM from scratch on middlebury templeSparseRing (README "Localization and SfM"): network
# matches of all pairs -> quantized database -> COLMAP two-view verification -> COLMAP's
# incremental mapper -> similarity alignment to the ground truth and camera errors.
# Usage: scripts/temple_sfm.sh [OUT] [extra matcher flags]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/temple_sfm}
shift || true
DATA=${CGMATCH_SHARED_DATA:-../shared/data}/multiview/middlebury_templeSparseRing
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
rm -rf "$OUT" && mkdir -p "$OUT"
set -x
# One camera for all views with the dataset's calibration (PINHOLE fx fy cx cy, from
# colmap_gt_model/cameras.txt): with a focal prior COLMAP verifies with the essential matrix.
# Only the intrinsics come from the ground truth; no pose does.
$CGMATCH database create --database_path "$OUT/database.db" --image_path "$DATA" --camera_mode single \
  --camera_model PINHOLE --camera_params "1520.4,1525.9,302.32,246.87"
$CGMATCH pairs exhaustive --database_path "$OUT/database.db" --output_path "$OUT/pairs.txt"
$CGMATCH match --image_path "$DATA" --pairs "$OUT/pairs.txt" --database_path "$OUT/database.db" "$@"
$CGMATCH verify --database_path "$OUT/database.db"
# Keep partial models (COLMAP discards those under 10 images) so that a partial result is
# measured rather than lost.
$CGMATCH map --database_path "$OUT/database.db" --image_path "$DATA" --output_path "$OUT/sparse" --min_model_size 3
$CGMATCH evaluate model --model_path "$OUT/sparse/0" --gt "$DATA/colmap_gt_model"
