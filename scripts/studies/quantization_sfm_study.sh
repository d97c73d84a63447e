#!/usr/bin/env bash
# Which quantization (cell size, max error, with and without --refine_keypoints) gives the best
# cameras in SfM from scratch, on the Strecha scenes: the raw matches of `reconstruct`'s pairs
# (every pair scored, each image's 5 best kept) are computed once per scene (`match --shard 1/1`),
# then imported with each quantization into a copy of the same database, verified and mapped
# with reconstruct's defaults, and evaluated against the GT after a similarity alignment.
# Usage: scripts/studies/quantization_sfm_study.sh [OUT] [SCENE...]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=out/quantization_sfm_study SCENES=(strecha_fountain-P11 strecha_entry-P10 strecha_castle-P19)
if [ $# -gt 0 ]; then OUT=$1; shift; fi
if [ $# -gt 0 ]; then SCENES=("$@"); fi
DATA=${CGMATCH_SHARED_DATA:-../shared/data}/multiview CGMATCH=${CGMATCH:-build/plugin/cgmatch}
VARIANTS=${VARIANTS:-"8,4 8,2 4,2 2,1 8,4,refine 4,2,refine"}
mkdir -p "$OUT"

for scene in "${SCENES[@]}"; do
  images=$DATA/$scene/images
  gt=$DATA/$scene/colmap_gt_model
  work=$OUT/$scene
  mkdir -p "$work"
  echo "######## $scene"
  if [ ! -s "$work/raw.txt" ]; then
    rm -f "$work/base.db"
    $CGMATCH database create --database_path "$work/base.db" --image_path "$images" >/dev/null
    $CGMATCH pairs exhaustive --image_path "$images" --output_path "$work/all.txt" >/dev/null
    start=$(date +%s)
    $CGMATCH pairs prune --image_path "$images" --pairs "$work/all.txt" --keep_top_k 5 \
      --output_path "$work/pairs.txt" 2>/dev/null | tail -1
    $CGMATCH match --image_path "$images" --pairs "$work/pairs.txt" --shard 1/1 --output "$work/raw.txt" \
      2>/dev/null | tail -1
    echo "raw matches: $(( $(date +%s) - start )) s"
  fi
  for variant in $VARIANTS; do
    IFS=, read -r cell error refine <<<"$variant"
    name=cell${cell}_err${error}${refine:+_refined}
    rm -rf "$work/$name" && mkdir -p "$work/$name/sparse"
    cp "$work/base.db" "$work/$name/database.db"
    $CGMATCH import-matches --database_path "$work/$name/database.db" --matches_path "$work/raw.txt" \
      --cell_size "$cell" --max_error "$error" ${refine:+--refine_keypoints} >"$work/$name/log.txt" 2>&1
    $CGMATCH verify --database_path "$work/$name/database.db" >>"$work/$name/log.txt" 2>&1
    $CGMATCH map --database_path "$work/$name/database.db" --image_path "$images" \
      --output_path "$work/$name/sparse" >>"$work/$name/log.txt" 2>&1 || true
    for model in "$work/$name"/sparse/*/; do
      [ -d "$model" ] || continue
      echo "== $scene $name: $model"
      $CGMATCH evaluate model --model_path "$model" --gt "$gt" | tail -2
    done
  done
done
