#!/usr/bin/env bash
# openMVG's SfM_quality_evaluation protocol on the Strecha scenes of ../shared/data (and the
# temple): `cgmatch reconstruct` with its defaults, and COLMAP 3.8 SIFT's own pipeline
# (feature_extractor -> exhaustive_matcher -> mapper, CPU) on the same images; each model
# against the ground truth after a similarity alignment (`cgmatch evaluate model`: registered,
# points, reprojection error, camera centre and rotation errors, median and max), and the time.
# COLMAP SIFT is also mapped with one camera for all images (its features and verified
# matches, the images moved to the first camera: what --ImageReader.single_camera 1 gives when
# no EXIF focal length is recorded), beside reconstruct's cameras grouped by size and EXIF.
# Usage: scripts/benchmarks/strecha_benchmark.sh [OUT] [SCENE...]   (SIFT=0 skips COLMAP SIFT;
#        UNREFINED=1 adds a `reconstruct --refine_keypoints=0` run)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/strecha_benchmark}
shift || true
DATA=${CGMATCH_SHARED_DATA:-../shared/data}/multiview
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
SCENES=("$@")
[ ${#SCENES[@]} -gt 0 ] || SCENES=(strecha_fountain-P11 strecha_entry-P10 strecha_castle-P19 middlebury_templeSparseRing)
mkdir -p "$OUT"

images_of() { if [ -d "$DATA/$1/images" ]; then echo "$DATA/$1/images"; else echo "$DATA/$1"; fi; }
report() {  # report LABEL SPARSE_FOLDER GT
  for model in "$2"/*/; do
    [ -d "$model" ] || { echo "== $1: no model"; continue; }
    echo "== $1: $model"
    $CGMATCH evaluate model --model_path "$model" --gt "$3" | tail -2
  done
}

for scene in "${SCENES[@]}"; do
  images=$(images_of "$scene")
  gt=$DATA/$scene/colmap_gt_model
  work=$OUT/$scene
  rm -rf "$work" && mkdir -p "$work"
  echo "######## $scene ($(ls "$images" | grep -ciE '\.(png|jpg|jpeg)$') images)"
  start=$(date +%s)
  $CGMATCH reconstruct --image_path "$images" --output_path "$work/cgmatch" >"$work/cgmatch.log" 2>&1 ||
    tail -3 "$work/cgmatch.log"
  echo "time cgmatch reconstruct: $(( $(date +%s) - start )) s"
  grep -E "^(images|model|time)" "$work/cgmatch.log" || true
  [ -d "$work/cgmatch/sparse" ] && report "$scene cgmatch reconstruct" "$work/cgmatch/sparse" "$gt"
  if [ "${UNREFINED:-0}" = 1 ]; then
    $CGMATCH reconstruct --image_path "$images" --output_path "$work/cgmatch_unrefined" --refine_keypoints=0 \
      >"$work/cgmatch_unrefined.log" 2>&1 || tail -3 "$work/cgmatch_unrefined.log"
    grep -E "^(model|time)" "$work/cgmatch_unrefined.log" || true
    [ -d "$work/cgmatch_unrefined/sparse" ] && report "$scene reconstruct --refine_keypoints=0" "$work/cgmatch_unrefined/sparse" "$gt"
  fi
  if [ "${SIFT:-1}" = 1 ]; then
    mkdir -p "$work/sift/sparse"
    start=$(date +%s)
    colmap feature_extractor --database_path "$work/sift/database.db" --image_path "$images" \
      --SiftExtraction.use_gpu 0 >"$work/sift.log" 2>&1
    colmap exhaustive_matcher --database_path "$work/sift/database.db" --SiftMatching.use_gpu 0 >>"$work/sift.log" 2>&1
    colmap mapper --database_path "$work/sift/database.db" --image_path "$images" --output_path "$work/sift/sparse" \
      >>"$work/sift.log" 2>&1 || tail -3 "$work/sift.log"
    echo "time COLMAP SIFT: $(( $(date +%s) - start )) s"
    report "$scene COLMAP SIFT" "$work/sift/sparse" "$gt"
    mkdir -p "$work/sift_single_camera/sparse"
    cp "$work/sift/database.db" "$work/sift_single_camera/database.db"
    python3 -c 'import sqlite3, sys
db = sqlite3.connect(sys.argv[1])
db.execute("UPDATE images SET camera_id = (SELECT min(camera_id) FROM cameras)")
db.execute("DELETE FROM cameras WHERE camera_id NOT IN (SELECT camera_id FROM images)")
db.commit()' "$work/sift_single_camera/database.db"
    colmap mapper --database_path "$work/sift_single_camera/database.db" --image_path "$images" \
      --output_path "$work/sift_single_camera/sparse" >"$work/sift_single_camera.log" 2>&1 ||
      tail -3 "$work/sift_single_camera.log"
    report "$scene COLMAP SIFT, one camera" "$work/sift_single_camera/sparse" "$gt"
  fi
done
