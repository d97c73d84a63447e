// Visual localization against a reference model, hloc's localize_sfm with COLMAP's
// estimators: each query's matches to its retrieved database images become 2D-3D
// correspondences through the model's tracks, COLMAP's absolute pose LO-RANSAC (P3P)
// estimates the pose and its pose refinement polishes it; when that fails the query
// takes the pose of its top-1 retrieved image, as hloc does.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "db_io/match_source.h"
#include "db_io/query_list.h"

namespace cgmatch {

struct LocalizerOptions {
  double max_error = 12.0;           // Absolute pose RANSAC threshold in pixels (hloc's default).
  double snap_radius = 4.0;          // Database-side match ends snap to the map's keypoints within this (px).
  size_t min_num_inliers = 0;        // Fewer RANSAC inliers count as a failure (0: COLMAP's verdict alone, as hloc).
  bool refine_focal_length = false;  // The query intrinsics are given; hloc keeps them.
  bool refine_extra_params = false;
  bool skip_failed_pairs = false;    // A pair whose matches cannot be loaded: warn and go on, or stop.
  unsigned seed = 0;                 // RANSAC PRNG seed, set per query (order-independent results).
  void Check() const;
};

struct QueryResult {
  std::string name;
  CameraPose pose;
  bool has_pose = false;       // False only when the query had no usable retrieved image at all.
  bool used_fallback = false;  // Pose copied from `fallback_image` (estimation failed).
  std::string fallback_image;
  std::string failure;         // Why the estimate failed (empty on success).
  size_t num_retrieved = 0;
  size_t num_failed_pairs = 0;
  size_t num_matches = 0;          // Raw matches over all retrieved images.
  size_t num_correspondences = 0;  // Distinct 2D-3D correspondences.
  size_t num_inliers = 0;
  double seconds = 0;              // Matching + estimation wall time.
};

class ReconstructionData;  // The model, kept opaque so that COLMAP headers stay in the .cc.

class QueryLocalizer {
 public:
  using WarningFn = std::function<void(const std::string&)>;

  QueryLocalizer(const std::string& reference_path, LocalizerOptions options);
  ~QueryLocalizer();

  // `retrieved`: database image names, best first. The source's pairs are (query, db image).
  QueryResult Localize(const QueryWithIntrinsics& query, const std::vector<std::string>& retrieved,
                       MatchSource& source, const WarningFn& warn = {}) const;

  bool HasImage(const std::string& name) const;
  std::vector<std::string> ImageNames() const;

 private:
  std::unique_ptr<ReconstructionData> model_;
  LocalizerOptions options_;
};

// Each query's retrieved images in file order, from a pairs list whose lines name one query
// and one model image (either order). Throws naming the pair when a line names two
// queries, two database images, or an image the model lacks.
std::vector<std::vector<std::string>> RetrievedImages(const std::vector<QueryWithIntrinsics>& queries,
                                                      const std::vector<ImagePair>& pairs,
                                                      const QueryLocalizer& localizer, const std::string& pairs_name);

}  // namespace cgmatch
