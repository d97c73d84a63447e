// An SfM model against ground truth, as `colmap model_aligner` compares them: a similarity
// transform (COLMAP's Reconstruction::Align on the camera centres of the images both models
// have) takes the model into the ground-truth frame, then each camera's centre and rotation
// error is measured there.
#pragma once

#include <string>
#include <vector>

namespace cgmatch {

struct AlignedImageError {
  std::string name;
  double position = 0;      // Camera-centre distance after alignment (ground-truth units).
  double rotation_deg = 0;  // Geodesic angle between the aligned and the true rotation.
};

struct ModelAlignment {
  size_t num_ground_truth = 0;  // Registered images of the ground truth.
  size_t num_common = 0;        // Of those, registered in the model too.
  double scale = 1;             // Of the similarity model -> ground truth.
  std::vector<AlignedImageError> images;  // Sorted by name.
  double median_position = 0, max_position = 0, median_rotation_deg = 0, max_rotation_deg = 0;
};

// Throws when a folder is not a model or fewer than 3 images are common.
ModelAlignment AlignModelToGroundTruth(const std::string& model_path, const std::string& ground_truth_path);

}  // namespace cgmatch
