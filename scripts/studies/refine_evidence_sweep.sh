#!/usr/bin/env bash
# The evidence threshold of --refine_keypoints (docs/quantization.md "Sub-pixel keypoints"):
# each scene's network matches once (`match --shard 1/1`, the flags of
# scripts/benchmarks/refine_keypoints_study.sh), then for every threshold the database from those raw
# matches (`database merge-shards --refine_keypoints --refine_epipolar_px X`; `none`: no
# refinement), the known-pose check and COLMAP's point triangulator with the GT poses.
#  - templeSparseRing: the raw matches of scripts/benchmarks/refine_keypoints_study.sh in OUT (all 120
#    pairs, `--rotations 0,180 --match_threshold 0.5`), made by it when missing;
#  - fountain-P11, the 8 map views of scripts/benchmarks/fountain_localization.sh, all 28 pairs.
# Usage: scripts/studies/refine_evidence_sweep.sh [OUT] [X ...]   (default: none 0 0.5 1 2 4)
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:-out/refine_study}
shift || true
THRESHOLDS=${*:-none 0 0.5 1 2 4}
SHARED=${CGMATCH_SHARED_DATA:-../shared/data}
CGMATCH=${CGMATCH:-build/plugin/cgmatch}
THREADS=${THREADS:-2}
mkdir -p "$OUT"

# $1: folder with base.db, pairs.txt, raw_matches.txt; $2: images; $3: reference model.
sweep() {
  local dir=$1 images=$2 reference=$3 px
  for px in $THRESHOLDS; do
    local variant=$dir/evidence_$px extra=()
    [ "$px" = none ] || extra=(--refine_keypoints --refine_epipolar_px "$px")
    rm -rf "$variant" && mkdir -p "$variant"
    cp "$dir/base.db" "$variant/database.db"
    $CGMATCH database merge-shards --database_path "$variant/database.db" --image_path "$images" \
      --pairs "$dir/pairs.txt" --shards "$dir/raw_matches.txt" "${extra[@]}" > "$variant/import.txt" 2>&1
    $CGMATCH verify --database_path "$variant/database.db" --reference_path "$reference" > "$variant/verify.txt"
    $CGMATCH triangulate --database_path "$variant/database.db" --reference_path "$reference" \
      --image_path "$images" --output_path "$variant/triangulated" > "$variant/triangulate.txt"
    echo "$(basename "$dir") --refine_epipolar_px $px: $(grep -h 'evidence:' "$variant/import.txt" | cut -d' ' -f3-6)" \
      "$(tail -n 1 "$variant/triangulate.txt" | sed 's/.*: //')"
  done
}

TEMPLE=$SHARED/multiview/middlebury_templeSparseRing
# The study's network run (and its unrefined variant) when OUT does not hold it yet.
[ -f "$OUT/raw_matches.txt" ] || CGMATCH=$CGMATCH THREADS=$THREADS SCENES=temple bash scripts/benchmarks/refine_keypoints_study.sh "$OUT" hloc
sweep "$OUT" "$TEMPLE" "$TEMPLE/colmap_gt_model"

FOUNTAIN=$SHARED/multiview/strecha_fountain-P11
F=$OUT/fountain_evidence
if [ ! -f "$F/raw_matches.txt" ]; then
  rm -rf "$F" && mkdir -p "$F"
  $CGMATCH split-model --model_path "$FOUNTAIN/colmap_gt_model" --query_names 0002.jpg,0005.jpg,0008.jpg \
    --output_path "$F/split" > /dev/null
  $CGMATCH database create --database_path "$F/base.db" --reference_path "$F/split/reference"
  $CGMATCH pairs exhaustive --database_path "$F/base.db" --output_path "$F/pairs.txt"
  $CGMATCH match --image_path "$FOUNTAIN/images" --pairs "$F/pairs.txt" --shard 1/1 --output "$F/raw_matches.txt" \
    --num_threads "$THREADS" 2> "$F/match.log"
fi
sweep "$F" "$FOUNTAIN/images" "$F/split/reference"
