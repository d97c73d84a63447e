#!/usr/bin/env bash
# What --refine_keypoints buys (docs/quantization.md "Sub-pixel keypoints"), on the scenes of
# ../shared/data with ground truth, against the unrefined keypoints and against COLMAP's SIFT:
#  - templeSparseRing (16 views): the network runs once (`match --shard 1/1`, the temple flags of
#    scripts/benchmarks/temple_sfm.sh); each variant's database is made from those raw matches by
#    `database merge-shards`, then (a) triangulated with the GT poses (known-pose verification,
#    COLMAP's point triangulator) and (b) reconstructed from scratch (COLMAP verification with
#    30 inliers, the incremental mapper, similarity alignment to the GT);
#  - the same steps with COLMAP's own SIFT (`colmap feature_extractor` + `exhaustive_matcher`);
#  - fountain-P11 (held out when the defaults were chosen; SCENES=temple skips it):
#    scripts/benchmarks/fountain_localization.sh without and with --refine_keypoints (map triangulated from
#    8 views with their GT poses, 3 held-out views localized), and COLMAP's SIFT triangulated
#    from the same 8 views.
# Every database starts from `database create --reference_path GT`, so ids and intrinsics are
# the GT's (only the intrinsics are used by the mapper; no pose is).
# Usage: scripts/benchmarks/refine_keypoints_study.sh [OUT] [variant ...]; variants: hloc, hloc_refined,
# hloc_mean (refinement with 0 iterations), hloc_refined_all (every raw match as evidence,
# --refine_epipolar_px 0), centroid, centroid_refined, sift (default: all).
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/refine_study}
shift || true
VARIANTS=${*:-hloc hloc_mean hloc_refined hloc_refined_all centroid centroid_refined sift}
SCENES=${SCENES:-temple fountain}
DATA=${CGMATCH_SHARED_DATA:-../shared/data}/multiview/middlebury_templeSparseRing
GT=$DATA/colmap_gt_model
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
THREADS=${THREADS:-2}
mkdir -p "$OUT"
set -x
if [ ! -f "$OUT/base.db" ]; then
  $CGMATCH database create --database_path "$OUT/base.db.tmp" --reference_path "$GT"
  mv "$OUT/base.db.tmp" "$OUT/base.db"
fi
[ -f "$OUT/pairs.txt" ] || $CGMATCH pairs exhaustive --database_path "$OUT/base.db" --output_path "$OUT/pairs.txt"
if [ ! -f "$OUT/raw_matches.txt" ]; then
  /usr/bin/time -v $CGMATCH match --image_path "$DATA" --pairs "$OUT/pairs.txt" --shard 1/1 \
    --output "$OUT/raw_matches.txt" --num_threads "$THREADS" --rotations 0,180 --match_threshold 0.5 \
    2> >(tee "$OUT/match_time.txt" >&2)
fi

evaluate() {  # $1: variant directory holding database.db
  local dir=$1
  cp "$dir/database.db" "$dir/tri.db"
  $CGMATCH verify --database_path "$dir/tri.db" --reference_path "$GT"
  $CGMATCH triangulate --database_path "$dir/tri.db" --reference_path "$GT" --image_path "$DATA" \
    --output_path "$dir/triangulated" | tee "$dir/triangulate.txt"
  cp "$dir/database.db" "$dir/sfm.db"
  $CGMATCH verify --database_path "$dir/sfm.db" --min_num_inliers 30
  $CGMATCH map --database_path "$dir/sfm.db" --image_path "$DATA" --output_path "$dir/sparse" --min_model_size 3 \
    --refine_intrinsics 0 --abs_pose_min_num_inliers 15 | tee "$dir/map.txt"
  for model in "$dir"/sparse/*/; do
    $CGMATCH evaluate model --model_path "$model" --gt "$GT" | tee -a "$dir/evaluate_model.txt"
  done
}

sift_features() {  # database, image root: SIFT for the database's images only
  sqlite3 "$1" "SELECT name FROM images ORDER BY image_id;" > "$(dirname "$1")/image_list.txt"
  colmap feature_extractor --database_path "$1" --image_path "$2" --image_list_path "$(dirname "$1")/image_list.txt" \
    --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads "$THREADS" > "$(dirname "$1")/sift.log" 2>&1
  # COLMAP's matcher verifies as it matches; the known-pose check and `verify` run again on copies
  # with the same rules as for the network's databases.
  colmap exhaustive_matcher --database_path "$1" --SiftMatching.use_gpu 0 \
    --SiftMatching.num_threads "$THREADS" >> "$(dirname "$1")/sift.log" 2>&1
}

for variant in $VARIANTS; do
  [[ " $SCENES " == *" temple "* ]] || break
  dir=$OUT/$variant
  rm -rf "$dir" && mkdir -p "$dir"
  cp "$OUT/base.db" "$dir/database.db"
  case $variant in
    sift) sift_features "$dir/database.db" "$DATA" ;;
    *)
      rule=${variant%%_*}
      extra=()
      case $variant in
        *_refined) extra=(--refine_keypoints) ;;
        *_refined_all) extra=(--refine_keypoints --refine_epipolar_px 0) ;;
        *_mean) extra=(--refine_keypoints --refine_iterations 0) ;;
      esac
      /usr/bin/time -v $CGMATCH database merge-shards --database_path "$dir/database.db" --image_path "$DATA" \
        --pairs "$OUT/pairs.txt" --shards "$OUT/raw_matches.txt" --quantization "$rule" "${extra[@]}" \
        > "$dir/import.txt" 2> "$dir/import_time.txt"
      ;;
  esac
  evaluate "$dir"
done

if [[ " $SCENES " == *" fountain "* ]]; then
  FOUNTAIN=${CGMATCH_SHARED_DATA:-../shared/data}/multiview/strecha_fountain-P11
  REFINE=0 bash scripts/benchmarks/fountain_localization.sh "$OUT/fountain_hloc" > "$OUT/fountain_hloc.log" 2>&1
  REFINE=1 bash scripts/benchmarks/fountain_localization.sh "$OUT/fountain_hloc_refined" > "$OUT/fountain_hloc_refined.log" 2>&1
  REFINE=1 REFINE_EPIPOLAR_PX=0 bash scripts/benchmarks/fountain_localization.sh "$OUT/fountain_hloc_refined_all" \
    > "$OUT/fountain_hloc_refined_all.log" 2>&1
  dir=$OUT/fountain_sift
  rm -rf "$dir" && mkdir -p "$dir"
  $CGMATCH database create --database_path "$dir/database.db" --reference_path "$OUT/fountain_hloc/reference"
  sift_features "$dir/database.db" "$FOUNTAIN/images"
  $CGMATCH verify --database_path "$dir/database.db" --reference_path "$OUT/fountain_hloc/reference"
  $CGMATCH triangulate --database_path "$dir/database.db" --reference_path "$OUT/fountain_hloc/reference" \
    --image_path "$FOUNTAIN/images" --output_path "$dir/map" | tee "$dir/triangulate.txt"
fi
