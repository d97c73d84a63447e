// SfM from a folder of images in one call (`cgmatch reconstruct`, `cgmatch.reconstruct`), as
// COLMAP's automatic_reconstructor does it: database -> pairs -> match -> verify -> map, into
// OUTPUT/database.db, OUTPUT/pairs.txt and OUTPUT/sparse/N. The stages are the separate
// commands' library calls with the same defaults; each finished stage is recorded in
// OUTPUT/stages.txt, so `resume` after a kill at any point redoes only the unfinished stage
// (matching resumes pair by pair, as `match --resume` does).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "db_io/pairs.h"
#include "localization/image_files.h"
#include "localization/sfm.h"
#include "matcher/matcher.h"
#include "plugin/pipeline.h"

namespace cgmatch {

// Where `--pairs auto` turns from the co-visibility pre-pass (n(n-1)/2 pairs scored, each
// image's 5 best matched: about 3.1 n pairs) to retrieval (each image's 10 most similar: about
// 7.3 n distinct pairs matched). With reconstruct's two rotations a pair is scored at both
// turns, and a pair retrieval finds is scored so before it is matched (the pre-pass's pairs
// keep their scores): the pre-pass costs more once n - 1 > 4.2 t_match / t_score + 14.6,
// 45 images for the temple's measured costs and 61 for fountain's; the smaller
// (docs/retrieval.md, "reconstruct --pairs auto").
constexpr int kAutoRetrievalAboveImages = 45;

// reconstruct's own defaults where they differ from the separate commands'.
inline ImageImportOptions ReconstructImageDefaults() {
  ImageImportOptions options;
  options.camera_mode = CameraMode::kGrouped;
  return options;
}
inline MatcherOptions ReconstructMatcherDefaults() {
  MatcherOptions options;
  options.rotations = {0, 180};
  options.rotation_choice = RotationChoice::kCovisibility;
  return options;
}

struct ReconstructOptions {
  std::string image_path;   // The images (every image file below it).
  std::string output_path;  // Created; holds database.db, pairs.txt, stages.txt, sparse/N.
  // "auto": every pair scored from the confidence maps, then each image's keep_top_k best
  // matched (the co-visibility pre-pass of `match --keep_top_k`); "exhaustive": every pair
  // matched; "retrieval": each image with its retrieval_num_matched most similar images by
  // `pairs retrieval`'s default descriptor (plugin/retrieval_step.h; kept in the database, so a
  // resumed run does not compute them again), every pair matched; any other value: a pairs file.
  //
  // "auto" is the co-visibility pre-pass up to auto_retrieval_above images, retrieval above:
  // the pre-pass scores every pair, so its cost grows with the square of the collection while
  // retrieval's grows with its size (docs/retrieval.md, "reconstruct --pairs auto").
  std::string pairs = "auto";
  int keep_top_k = 5;         // For "auto" up to auto_retrieval_above images.
  int retrieval_num_matched = 10;  // For "retrieval", and "auto" above auto_retrieval_above images.
  int auto_retrieval_above = kAutoRetrievalAboveImages;
  bool resume = false;        // Continue an interrupted run in output_path (same options).
  // As `match --refine_keypoints` (its default evidence). On, unlike `match`: with the
  // grouped cameras it lowers the largest camera error on all four scenes measured (temple,
  // fountain-P11, entry-P10, castle-P19) and the median on three, and it is what registers
  // the temple's 16 views (docs/measured_results.md).
  bool refine_keypoints = true;
  // Cameras as COLMAP makes them (size and EXIF focal length), one per group of images
  // that the size and EXIF cannot tell apart (CameraMode::kGrouped) instead of COLMAP's
  // one per image: on the Strecha scenes and the temple (no EXIF focal length) it lowers
  // the median and the largest camera error on every scene, docs/measured_results.md.
  ImageImportOptions images = ReconstructImageDefaults();
  // No weights: the shipped ones. Rotations 0 and 180, the turn chosen by co-visibility: an
  // upside-down view (half of the temple ring) matches, at one match per pair.
  MatcherOptions matcher = ReconstructMatcherDefaults();
  size_t cache_bytes = kDefaultFeatureCacheBytes;
  VerificationOptions verification;
  MapperOptions mapper;
  void Check() const;  // Throws std::invalid_argument naming the option.
};

struct ReconstructStage {
  std::string name;      // "database", "pairs", "match", "verify", "map".
  double seconds = 0;    // 0 when it was done by an earlier run (resumed).
  bool resumed = false;  // Finished by an earlier run.
};

struct ReconstructResult {
  std::vector<ReconstructStage> stages;
  size_t num_images = 0;
  std::vector<std::string> skipped_images;  // With images.skip_bad_images: "name: why".
  std::string pair_strategy;                // "co-visibility top 5 of every pair", "retrieval top 10", ...
  size_t num_pairs = 0;                     // Listed.
  size_t num_pairs_matched = 0;             // After the co-visibility selection.
  VerificationStats verification;           // Zero when resumed past it.
  std::string matcher;                      // Empty when resumed past matching.
  std::vector<std::string> model_paths;     // OUTPUT/sparse/N, largest first.
  std::vector<ModelStats> models;           // The same order.
};

// `starting(stage)` is called as each stage that this run does begins (for a progress line).
ReconstructResult Reconstruct(const ReconstructOptions& options, const StepCallbacks& callbacks = {},
                              const std::function<void(const std::string& stage)>& starting = {});

}  // namespace cgmatch
