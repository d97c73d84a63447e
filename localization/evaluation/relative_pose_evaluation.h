// Relative-pose benchmark from ground-truth poses, as ELoFTR/LoFTR evaluate MegaDepth and
// ScanNet: the essential matrix from the matches (OpenCV RANSAC on normalized coordinates,
// threshold 0.5 px over the mean focal), the rotation and translation-direction angles of
// the recovered pose against the ground truth, pose AUC at 5/10/20 degrees over pairs, and
// matching precision (symmetric epipolar distance under the true E below 5e-4).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "db_io/camera_models.h"
#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "localization/evaluation/homography_evaluation.h"

namespace cgmatch {

struct PosedImage {
  std::string name;
  Camera camera;
  CameraPose pose;  // World-to-camera.
};

// Registered images of a COLMAP model, sorted by name.
std::vector<PosedImage> ReadPosedImages(const std::string& model_path);

// Angle between the optical axes of two cameras (degrees).
double ViewingAngleDeg(const CameraPose& a, const CameraPose& b);

// Every pair (sorted names) whose optical axes are within max_angle_deg: the pairs that
// share enough of the scene to be matched at all, the role of the overlap score in
// MegaDepth's test pairs.
std::vector<ImagePair> OverlappingPairs(const std::vector<PosedImage>& images, double max_angle_deg);

struct RelativePoseEvalOptions {
  double ransac_threshold_px = 0.5;     // Divided by the mean focal length of the pair (ELoFTR).
  double ransac_confidence = 0.99999;
  double epipolar_threshold = 5e-4;     // Squared symmetric epipolar distance, normalized coordinates.
  std::vector<double> auc_thresholds{5, 10, 20};  // Degrees.
  // 0: RANSAC sees the matches in the given order. Otherwise they are shuffled with this seed
  // first: OpenCV's RANSAC draws its samples from a fixed generator and keeps the best minimal
  // sample without refinement, so the order alone decides the estimate; several seeds measure
  // the protocol's own spread.
  unsigned ransac_order_seed = 0;
  void Check() const;
};

struct RelativePoseResult {
  size_t num_matches = 0;
  size_t num_inliers = 0;
  double precision = 0;  // Share of matches under the epipolar threshold (0 without matches).
  double rotation_error_deg = std::numeric_limits<double>::infinity();
  double translation_error_deg = std::numeric_limits<double>::infinity();  // Direction only, sign-free.
  double PoseError() const { return std::max(rotation_error_deg, translation_error_deg); }
};

// `matches` in COLMAP pixel coordinates of the two images (first pixel centre at 0.5).
RelativePoseResult EvaluateRelativePose(const std::vector<PointMatch>& matches, const PosedImage& image0,
                                        const PosedImage& image1, const RelativePoseEvalOptions& options);

}  // namespace cgmatch
