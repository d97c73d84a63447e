#!/usr/bin/env bash
# SfM from scratch on middlebury templeSparseRing (README "Localization and SfM"): network
# matches of all pairs -> quantized database -> COLMAP two-view verification -> COLMAP's
# incremental mapper -> similarity alignment to the ground truth and camera errors.
# Usage: scripts/benchmarks/temple_sfm.sh [OUT] [matcher flags]
# Default matcher flags: --rotations 0,180 (the ring's second half is upside down) and
# --match_threshold 0.5 (README "Localization": why, and how the settings were chosen).
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/temple_sfm}
shift || true
if [ $# -eq 0 ]; then set -- --rotations 0,180 --match_threshold 0.5; fi
MIN_INLIERS=${MIN_INLIERS:-30}
ABS_POSE_MIN_INLIERS=${ABS_POSE_MIN_INLIERS:-15}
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
# Views that do not overlap still share chance matches between repeated columns; COLMAP's
# RANSAC verifies up to ~30 of them (README "Localization"), hence the stricter minimum.
$CGMATCH verify --database_path "$OUT/database.db" --min_num_inliers "$MIN_INLIERS"
# The calibration is known, so bundle adjustment keeps it; quantized semi-dense tracks are
# short on a 16-view ring, so registration accepts 15 2D-3D inliers (COLMAP: 30). Partial
# models are kept (COLMAP discards those under 10 images) so a partial result is measured.
$CGMATCH map --database_path "$OUT/database.db" --image_path "$DATA" --output_path "$OUT/sparse" --min_model_size 3 \
  --refine_intrinsics 0 --abs_pose_min_num_inliers "$ABS_POSE_MIN_INLIERS"
for model in "$OUT"/sparse/*/; do $CGMATCH evaluate model --model_path "$model" --gt "$DATA/colmap_gt_model"; done
