#!/usr/bin/env bash
# Retrieval on every real scene of ../shared/data in one collection: fountain-P11, castle-P19,
# entry-P10, the temple ring and graf, with the 82 training photos as distractors (144 images).
# Ground truth: an image's partners are the images of its scene sharing >= 20 points of COLMAP's
# SIFT triangulated with the GT poses (graf, a planar sequence without poses: every other graf
# image). Candidates, each timed:
#   - cgmatch pairs retrieval, VLAD and GeM of the network's coarse features (a second run shows
#     the search alone, with the descriptors reused);
#   - COLMAP 3.8's vocabulary tree: SIFT feature_extractor, a tree built from the collection by
#     vocab_tree_builder (none can be downloaded here), vocab_tree_retriever;
#   - exhaustive co-visibility scoring (`pairs prune --scores_output` over every pair, ranked).
# Then scripts/benchmarks/retrieval_eval.py's recall@5/10/20 for each. docs/retrieval.md holds the figures.
# Usage: [THREADS=2] [SKIP_COVISIBILITY=1] scripts/benchmarks/retrieval_benchmark.sh [OUT]
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=$(mkdir -p "${1:-out/retrieval_benchmark}" && cd "${1:-out/retrieval_benchmark}" && pwd)
CGMATCH=$(realpath "${CGMATCH:-build/plugin/cgmatch}")
THREADS=${THREADS:-2}
SHARED=$(realpath "${CGMATCH_SHARED_DATA:-../shared/data}")
C=$OUT/collection
timed() { local log=$1; shift; /usr/bin/time -f "%e s wall, %M KB peak RSS" -o "$log.time" "$@" > "$log" 2>&1; }

# The collection: links under one root, a folder per scene.
if [ ! -d "$C" ]; then
  mkdir -p "$C.tmp"
  for spec in fountain:multiview/strecha_fountain-P11/images castle:multiview/strecha_castle-P19/images \
              entry:multiview/strecha_entry-P10/images temple:multiview/middlebury_templeSparseRing \
              graf:homography/oxford_graf; do
    mkdir -p "$C.tmp/${spec%%:*}"
    for f in "$SHARED/${spec#*:}"/*.jpg "$SHARED/${spec#*:}"/*.png; do [ -f "$f" ] && ln -s "$f" "$C.tmp/${spec%%:*}/"; done
  done
  mkdir -p "$C.tmp/train"
  for f in "$SHARED"/train_photos/*/*; do
    case "${f,,}" in *.jpg|*.jpeg|*.png) ln -s "$f" "$C.tmp/train/$(basename "$(dirname "$f")")_$(basename "$f")" ;; esac
  done
  mv "$C.tmp" "$C"
fi

# Ground truth per posed scene: SIFT (COLMAP 3.8 defaults) triangulated with the GT poses.
SCENE_ARGS=()
for spec in fountain:strecha_fountain-P11 castle:strecha_castle-P19 entry:strecha_entry-P10 \
            temple:middlebury_templeSparseRing; do
  scene=${spec%%:*}; gt=$SHARED/multiview/${spec#*:}/colmap_gt_model; dir=$OUT/gt/$scene
  if [ ! -f "$dir/model/points3D.txt" ]; then
    rm -rf "$dir" && mkdir -p "$dir/model.bin" "$dir/model"
    "$CGMATCH" database create --database_path "$dir/sift.db" --reference_path "$gt" > "$dir/create.log"
    colmap feature_extractor --database_path "$dir/sift.db" --image_path "$C/$scene" \
      --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads "$THREADS" > "$dir/sift.log" 2>&1
    colmap exhaustive_matcher --database_path "$dir/sift.db" --SiftMatching.use_gpu 0 \
      --SiftMatching.num_threads "$THREADS" >> "$dir/sift.log" 2>&1
    "$CGMATCH" verify --database_path "$dir/sift.db" --reference_path "$gt" > "$dir/verify.log"
    "$CGMATCH" triangulate --database_path "$dir/sift.db" --reference_path "$gt" --image_path "$C/$scene" \
      --output_path "$dir/model.bin" > "$dir/triangulate.log"
    colmap model_converter --input_path "$dir/model.bin" --output_path "$dir/model" --output_type TXT >> "$dir/sift.log" 2>&1
  fi
  SCENE_ARGS+=(--scene "$scene=$dir/model")
done
GRAF=$(cd "$C/graf" && ls | paste -sd,)

K=20
# cgmatch: each descriptor twice, the second run reusing the stored descriptors.
for descriptor in vlad gem; do
  rm -f "$OUT/$descriptor.db"
  for run in 1 2; do
    timed "$OUT/cgmatch_${descriptor}_run$run.log" "$CGMATCH" pairs retrieval --image_path "$C" --num_matched $K \
      --descriptor $descriptor --descriptors_path "$OUT/$descriptor.db" --num_threads "$THREADS" \
      --output_path "$OUT/pairs_cgmatch_$descriptor.txt"
  done
done

# COLMAP's vocabulary tree over SIFT.
vt=$OUT/vocab_tree
if [ ! -f "$vt/pairs.txt" ]; then
  rm -rf "$vt" && mkdir -p "$vt"
  timed "$vt/extract.log" colmap feature_extractor --database_path "$vt/sift.db" --image_path "$C" \
    --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads "$THREADS"
  timed "$vt/build.log" colmap vocab_tree_builder --database_path "$vt/sift.db" --vocab_tree_path "$vt/tree.bin"
  timed "$vt/retrieve.log" colmap vocab_tree_retriever --database_path "$vt/sift.db" --vocab_tree_path "$vt/tree.bin" \
    --num_images $((K + 1))
  # "Querying for image NAME [i/n]" then "  image_id=..., image_name=NAME, score=S" per result, best first.
  awk -v k=$K '/Querying for image/ { q = $4; n = 0; next }
       /image_name=/ { match($0, /image_name=[^,]*/); d = substr($0, RSTART + 11, RLENGTH - 11);
                       if (d != q && n < k) { print q, d; n++ } }' "$vt/retrieve.log" > "$vt/pairs.txt"
fi
cp "$vt/pairs.txt" "$OUT/pairs_colmap_vocab_tree.txt"

# Exhaustive co-visibility scoring, ranked per image.
if [ -z "${SKIP_COVISIBILITY:-}" ] && [ ! -f "$OUT/pairs_covisibility.txt" ]; then
  "$CGMATCH" pairs exhaustive --image_path "$C" --output_path "$OUT/all_pairs.txt" > /dev/null
  timed "$OUT/covisibility.log" "$CGMATCH" pairs prune --image_path "$C" --pairs "$OUT/all_pairs.txt" \
    --output_path "$OUT/covisibility_kept.txt" --scores_output "$OUT/covisibility_scores.txt" --resize_max 640 \
    --num_threads "$THREADS"
  awk -v k=$K '!/^#/ { print $1, $2, $3; print $2, $1, $3 }' "$OUT/covisibility_scores.txt" |
    sort -k1,1 -k3,3gr -k2,2 | awk -v k=$K '{ if (++n[$1] <= k) print $1, $2 }' > "$OUT/pairs_covisibility.txt"
fi

/usr/bin/python3 scripts/benchmarks/retrieval_eval.py "${SCENE_ARGS[@]}" --all_pairs "graf=$GRAF" "$OUT"/pairs_*.txt | tee "$OUT/recall.md"
for log in "$OUT"/cgmatch_*_run*.log; do echo "== $(basename "$log"): $(tail -3 "$log" | head -2 | tr '\n' ' ') $(cat "$log.time")"; done
for log in "$vt"/*.log "$OUT"/covisibility.log; do [ -f "$log.time" ] && echo "== $(basename "$log"): $(cat "$log.time")"; done
exit 0
