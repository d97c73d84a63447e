#!/usr/bin/env bash
# A localization benchmark run end to end, as hloc's Aachen pipeline runs it, on the real scenes
# of ../shared/data (scripts/benchmarks/localization_benchmark_models.py puts them in one world, 1000 m
# apart): the database is castle-P19 and entry-P10 without their held-out queries, plus
# fountain-P11 and the temple ring as distractors. The reference model is COLMAP's SIFT
# triangulated with the GT poses (as Aachen's SIFT model; scripts/benchmarks/retrieval_benchmark.sh makes
# it); map pairs by `pairs covisibility` (20 per image) -> match -> verify -> triangulate with the
# GT poses; each query paired by retrieval (K = 10, 20, 50; each candidate) -> match (each pair
# once) -> localize ->
# evaluate localization in Aachen's bins. scripts/benchmarks/localization_benchmark_check.py then lists
# every query whose pose is confidently wrong (localized, yet past the coarsest bin).
# Needs scripts/benchmarks/retrieval_benchmark.sh's output (its collection, SIFT models, vocabulary tree).
# Usage: [KS="10 20 50"] [CANDIDATES="vlad gem vocab_tree"] scripts/benchmarks/localization_benchmark.sh [OUT] [RETRIEVAL_OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=$(mkdir -p "${1:-out/localization_benchmark}" && cd "${1:-out/localization_benchmark}" && pwd)
R=$(cd "${2:-out/retrieval_benchmark}" && pwd)
CGMATCH=$(realpath "${CGMATCH:-build/plugin/cgmatch}")
THREADS=${THREADS:-2}
KS=${KS:-10 20 50}
CANDIDATES=${CANDIDATES:-vlad gem vocab_tree}
SHARED=$(realpath "${CGMATCH_SHARED_DATA:-../shared/data}")
C=$R/collection
timed() { local log=$1; shift; /usr/bin/time -f "%e s wall, %M KB peak RSS" -o "$log.time" "$@" > "$log" 2>&1; }
MV=$SHARED/multiview

if [ ! -f "$OUT/map/points3D.bin" ] && [ ! -f "$OUT/map/points3D.txt" ]; then
  if [ ! -f "$OUT/map.db" ]; then
    rm -rf "$OUT/models"
    /usr/bin/python3 scripts/benchmarks/localization_benchmark_models.py --output_path "$OUT/models" \
      --scene "castle=$MV/strecha_castle-P19/colmap_gt_model,$R/gt/castle/model:0001.jpg,0004.jpg,0007.jpg,0010.jpg,0013.jpg,0016.jpg" \
      --scene "entry=$MV/strecha_entry-P10/colmap_gt_model,$R/gt/entry/model:0001.jpg,0004.jpg,0007.jpg" \
      --scene "fountain=$MV/strecha_fountain-P11/colmap_gt_model,$R/gt/fountain/model" \
      --scene "temple=$MV/middlebury_templeSparseRing/colmap_gt_model,$R/gt/temple/model"
    "$CGMATCH" database create --database_path "$OUT/map.db" --reference_path "$OUT/models/reference_poses" > "$OUT/create.log"
    "$CGMATCH" pairs covisibility --reference_path "$OUT/models/reference" --num_matched 20 --output_path "$OUT/pairs_map.txt"
  fi
  # Resumable: a run stopped here continues where the database stands.
  timed "$OUT/match.log" "$CGMATCH" match --image_path "$C" --pairs "$OUT/pairs_map.txt" --database_path "$OUT/map.db" \
    --num_threads "$THREADS" --resume
  "$CGMATCH" verify --database_path "$OUT/map.db" --reference_path "$OUT/models/reference_poses" > "$OUT/verify.log"
  rm -rf "$OUT/map.tmp" && mkdir -p "$OUT/map.tmp"
  "$CGMATCH" triangulate --database_path "$OUT/map.db" --reference_path "$OUT/models/reference_poses" --image_path "$C" \
    --output_path "$OUT/map.tmp" > "$OUT/triangulate.log"
  mv "$OUT/map.tmp" "$OUT/map"
fi
Q=$OUT/models/queries_with_intrinsics.txt
cut -d' ' -f1 "$Q" > "$OUT/query_names.txt"
awk 'NR % 2 == 1 && !/^#/ { print $10 }' "$OUT/models/reference_poses/images.txt" | sort > "$OUT/db_names.txt"

# Every candidate's pairs for every K.
for candidate in $CANDIDATES; do
  for k in $KS; do
    pairs=$OUT/pairs_${candidate}_$k.txt
    case $candidate in
      vlad|gem)
        timed "$OUT/retrieval_${candidate}_$k.log" "$CGMATCH" pairs retrieval --image_path "$C" --database_path "$OUT/map.db" \
          --query_list "$Q" --num_matched "$k" --descriptor "$candidate" --descriptors_path "$OUT/descriptors_$candidate.db" \
          --num_threads "$THREADS" --output_path "$pairs" ;;
      vocab_tree)
        timed "$OUT/retrieval_${candidate}_$k.log" colmap vocab_tree_retriever --database_path "$R/vocab_tree/sift.db" \
          --vocab_tree_path "$R/vocab_tree/tree.bin" --query_image_list_path "$OUT/query_names.txt" \
          --database_image_list_path "$OUT/db_names.txt" --num_images "$k"
        awk '/Querying for image/ { q = $4; next }
             /image_name=/ { match($0, /image_name=[^,]*/); d = substr($0, RSTART + 11, RLENGTH - 11); if (d != q) print q, d }' \
          "$OUT/retrieval_${candidate}_$k.log" > "$pairs" ;;
    esac
  done
done
# Each (query, database image) pair is matched once (hloc's match step), and every run of
# localize takes its pairs' matches from there; a query's time is its pairs' matching time plus
# its estimation.
awk 'NF == 2 && !seen[$0]++' "$OUT"/pairs_*_*.txt > "$OUT/pairs_loc_union.txt"  # awk: files may lack a final newline
touch "$OUT/pairs_loc_matched.txt" "$OUT/matches_loc.txt"
grep -vxF -f "$OUT/pairs_loc_matched.txt" "$OUT/pairs_loc_union.txt" > "$OUT/pairs_loc_new.txt" || true
if [ -s "$OUT/pairs_loc_new.txt" ]; then
  n=$(find "$OUT" -maxdepth 1 -name 'match_loc_*.log' | wc -l)
  timed "$OUT/match_loc_$n.log" "$CGMATCH" match --image_path "$C" --pairs "$OUT/pairs_loc_new.txt" --shard 1/1 \
    --output "$OUT/matches_loc_$n.txt" --num_threads "$THREADS"
  cat "$OUT/matches_loc_$n.txt" >> "$OUT/matches_loc.txt"
  cat "$OUT/pairs_loc_new.txt" >> "$OUT/pairs_loc_matched.txt"
  echo "matched $(wc -l < "$OUT/pairs_loc_new.txt") query pairs: $(cat "$OUT/match_loc_$n.log.time")"
fi

for candidate in $CANDIDATES; do
  for k in $KS; do
    pairs=$OUT/pairs_${candidate}_$k.txt
    poses=$OUT/poses_${candidate}_$k.txt
    rm -f "$poses" "$OUT/poses_${candidate}_$k.csv"
    timed "$OUT/localize_${candidate}_$k.log" "$CGMATCH" localize --reference_path "$OUT/map" --queries "$Q" --pairs "$pairs" \
      --matches_path "$OUT/matches_loc.txt" --output_path "$poses" --log_path "$OUT/poses_${candidate}_$k.csv"
    "$CGMATCH" evaluate localization --poses "$poses" --gt "$OUT/models/gt" --queries "$Q" > "$OUT/evaluate_${candidate}_$k.txt"
    echo "== $candidate, K=$k: $(tr '\n' ' ' < "$OUT/evaluate_${candidate}_$k.txt")"
    /usr/bin/python3 scripts/benchmarks/localization_benchmark_check.py --gt "$OUT/models/gt" --log "$OUT/poses_${candidate}_$k.csv" \
      --pairs "$pairs"
  done
done
