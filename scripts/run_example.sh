#!/usr/bin/env bash
# The main job on generated examples, from a fresh machine: install, build, then
#   scene with known poses -> raw matches -> cgmatch import (quantized keypoints/matches)
#   -> colmap geometric verification -> colmap point_triangulator with the known poses.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-out/example}
start=$(date +%s)
phase() { echo "== [$(( $(date +%s) - start )) s] $*"; }
phase "dependencies (scripts/install_deps.sh)"
bash scripts/install_deps.sh
phase "build (Release)"
bash scripts/build.sh   # exits 1 with the compiler's or CMake's error when the build fails
phase "the example"
CGMATCH=build/plugin/cgmatch
rm -rf "$OUT" && mkdir -p "$OUT"
set -x
$CGMATCH version
$CGMATCH example --output_path "$OUT"
$CGMATCH database create --database_path "$OUT/database.db" --reference_path "$OUT/gt_model"
$CGMATCH import-matches --database_path "$OUT/database.db" --image_path "$OUT/images" \
  --matches_path "$OUT/matches.txt" 2>/dev/null
colmap matches_importer --database_path "$OUT/database.db" --match_list_path "$OUT/pairs.txt" \
  --match_type pairs --SiftMatching.use_gpu 0 >"$OUT/verify.log" 2>&1
$CGMATCH database info --database_path "$OUT/database.db"
mkdir -p "$OUT/triangulated"
colmap point_triangulator --database_path "$OUT/database.db" --image_path "$OUT/images" \
  --input_path "$OUT/gt_model" --output_path "$OUT/triangulated" >"$OUT/triangulate.log" 2>&1
colmap model_analyzer --path "$OUT/triangulated" 2>&1 | sed 's/^I[0-9]* [0-9:.]* *[0-9]* [a-z_]*\.cc:[0-9]*\] //'
$CGMATCH export-hloc --database_path "$OUT/database.db" --output_path "$OUT/hloc" 2>/dev/null
# The network end to end on a rendered scene (cgmatch demo): match -> quantize -> database
# -> known-pose verification -> COLMAP triangulation -> localize 2 held-out views -> evaluate.
$CGMATCH demo --output_path "$OUT/demo" 2>&1 | \
  grep -E '^(rendered|matcher|pairs:|verified|map:|query|localized)'
set +x
phase "done"
