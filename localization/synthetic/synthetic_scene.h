// Correspondences with known geometry: random 3D points projected into the posed
// cameras of a COLMAP model, with pixel noise and outliers. Used by the integration
// tests (GT models in ../shared/data) and by `cgmatch example`, which also makes the
// model itself (a ring of cameras around a cloud of points) and images of the right size.
#pragma once

#include <string>
#include <vector>

#include "db_io/camera_models.h"
#include "db_io/query_list.h"
#include "db_io/raw_matches_text.h"

namespace cgmatch {

struct SyntheticMatchOptions {
  int num_points = 3000;        // 3D points sampled around the cameras' common focus.
  double noise_px = 0.5;        // Gaussian pixel noise (standard deviation).
  double outlier_ratio = 0.1;   // Extra random matches per pair, relative to its inliers.
  double scene_radius = 0.0;    // 0: a quarter of the mean camera distance to the focus.
  unsigned seed = 0;
  void Check() const;
};

// Matches for each pair in pixels of the model's cameras (RawMatch: hloc's convention).
std::vector<PairMatches> SynthesizeMatches(const std::string& model_path, const std::vector<ImagePair>& pairs,
                                           const SyntheticMatchOptions& options);

struct SyntheticSceneOptions {
  int num_images = 8;
  int width = 640;
  int height = 480;
  double focal = 600;
  unsigned seed = 0;
};

// Writes `images/` (textured noise PNGs of the cameras' size), `gt_model/` (COLMAP text
// model, PINHOLE, points3D empty) into output_path.
void WriteSyntheticScene(const std::string& output_path, const SyntheticSceneOptions& options);

// A COLMAP text model of posed images sharing one camera (points3D empty): the ground
// truth of a generated scene (e.g. `cgmatch demo`'s rendered views).
void WritePosedModel(const std::string& model_path, const Camera& camera,
                     const std::vector<std::pair<std::string, CameraPose>>& images);

}  // namespace cgmatch
