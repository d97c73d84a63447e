#!/usr/bin/env bash
# COLMAP 3.8 (Debian bookworm's `colmap`) and COLMAP 4.2.1 (Debian sid's, scripts/colmap4) on
# the same cgmatch databases, side by side (docs/formats.md, "COLMAP 3.8 and 4.2.1"):
#   - temple SfM from scratch: network matches (shipped weights, --rotations 0,180,
#     --keep_top_k 3), each COLMAP's own verification and mapper with the known calibration
#     kept, camera errors against the ground truth (cgmatch evaluate model);
#   - fountain-P11 triangulation with the ground-truth poses: exhaustive network matches, each
#     COLMAP's verification and point_triangulator, model_analyzer's figures.
# Usage: scripts/benchmarks/colmap_versions_sfm.sh [OUT]   (needs scripts/install_colmap4.sh's root)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/colmap_versions}
DATA=${CGMATCH_SHARED_DATA:-../shared/data}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
COLMAP4=scripts/colmap4
TEMPLE=$(realpath "$DATA/multiview/middlebury_templeSparseRing")
FOUNTAIN=$(realpath "$DATA/multiview/strecha_fountain-P11")
rm -rf "$OUT" && mkdir -p "$OUT"
OUT=$(realpath "$OUT")
summary() { sed -n 's/.*\] //; /^\(Registered images\|Points\|Mean track length\|Mean reprojection error\)/p'; }

echo "== temple: network matches"
$CGMATCH database create --database_path "$OUT/temple.db" --image_path "$TEMPLE" --camera_mode single \
  --camera_model PINHOLE --camera_params "1520.4,1525.9,302.32,246.87" >/dev/null
$CGMATCH pairs exhaustive --database_path "$OUT/temple.db" --output_path "$OUT/temple_pairs.txt" >/dev/null
$CGMATCH match --image_path "$TEMPLE" --pairs "$OUT/temple_pairs.txt" --database_path "$OUT/temple.db" \
  --rotations 0,180 --keep_top_k 3 2>/dev/null | tail -1
FIXED=(--Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_principal_point 0 --Mapper.ba_refine_extra_params 0
       --Mapper.num_threads 2)
for version in 3.8 4.2.1; do
  db=$OUT/temple_$version.db sparse=$OUT/temple_sparse_$version
  cp "$OUT/temple.db" "$db"
  mkdir -p "$sparse"
  if [ "$version" = 3.8 ]; then
    colmap matches_importer --database_path "$db" --match_list_path "$OUT/temple_pairs.txt" --match_type pairs \
      --SiftMatching.use_gpu 0 >"$OUT/temple_verify_$version.log" 2>&1
    colmap mapper --database_path "$db" --image_path "$TEMPLE" --output_path "$sparse" "${FIXED[@]}" \
      >"$OUT/temple_map_$version.log" 2>&1
  else
    $COLMAP4 matches_importer --database_path "$db" --match_list_path "$OUT/temple_pairs.txt" --match_type pairs \
      --FeatureMatching.use_gpu 0 >"$OUT/temple_verify_$version.log" 2>&1
    $COLMAP4 mapper --database_path "$db" --image_path "$TEMPLE" --output_path "$sparse" "${FIXED[@]}" \
      >"$OUT/temple_map_$version.log" 2>&1
  fi
  for model in "$sparse"/*/; do
    echo "== temple SfM, COLMAP $version: $model"
    $CGMATCH evaluate model --model_path "$model" --gt "$TEMPLE/colmap_gt_model"
  done
done

echo "== fountain-P11: network matches, ground-truth poses"
$CGMATCH database create --database_path "$OUT/fountain.db" --reference_path "$FOUNTAIN/colmap_gt_model" >/dev/null
$CGMATCH pairs exhaustive --database_path "$OUT/fountain.db" --output_path "$OUT/fountain_pairs.txt" >/dev/null
$CGMATCH match --image_path "$FOUNTAIN/images" --pairs "$OUT/fountain_pairs.txt" --database_path "$OUT/fountain.db" \
  2>/dev/null | tail -1
for version in 3.8 4.2.1; do
  db=$OUT/fountain_$version.db tri=$OUT/fountain_tri_$version
  cp "$OUT/fountain.db" "$db"
  mkdir -p "$tri"
  echo "== fountain triangulation, COLMAP $version"
  if [ "$version" = 3.8 ]; then
    colmap matches_importer --database_path "$db" --match_list_path "$OUT/fountain_pairs.txt" --match_type pairs \
      --SiftMatching.use_gpu 0 >"$OUT/fountain_verify_$version.log" 2>&1
    colmap point_triangulator --database_path "$db" --image_path "$FOUNTAIN/images" \
      --input_path "$FOUNTAIN/colmap_gt_model" --output_path "$tri" >"$OUT/fountain_tri_$version.log" 2>&1
    colmap model_analyzer --path "$tri" 2>&1 | summary
  else
    $COLMAP4 matches_importer --database_path "$db" --match_list_path "$OUT/fountain_pairs.txt" --match_type pairs \
      --FeatureMatching.use_gpu 0 >"$OUT/fountain_verify_$version.log" 2>&1
    $COLMAP4 point_triangulator --database_path "$db" --image_path "$FOUNTAIN/images" \
      --input_path "$FOUNTAIN/colmap_gt_model" --output_path "$tri" >"$OUT/fountain_tri_$version.log" 2>&1
    $COLMAP4 model_analyzer --path "$tri" 2>&1 | summary
  fi
done
