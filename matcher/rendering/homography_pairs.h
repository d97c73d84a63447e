// Self-supervised training pairs from photos (docs/method.md, training issue):
// a random crop, a random homography (rotation, scale, shear, tilt, perspective, translation)
// and photometric augmentation. Deterministic: sample k of a seed is always the same pair.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "matcher/image_warp.h"
#include "matcher/rendering/scene_renderer.h"
#include "matcher/rendering/homography_pair_options.h"

namespace cgmatch {

// The geometry of a rendered pair: depth maps, intrinsics and poses of both views.
struct DepthGeometry {
  cv::Mat depth0, depth1;
  PinholeCamera camera0, camera1;
  ViewPose pose0, pose1;
};

struct TrainingPair {
  cv::Mat image0, image1;  // CV_32F in [0, 1], height x width.
  cv::Matx33d H = cv::Matx33d::eye();  // image0 pixel -> image1 pixel (0-based), homography pairs.
  std::optional<DepthGeometry> depth;  // Set for rendered pairs (H is then unused).
};

// Gamma, contrast, brightness, blur, noise and JPEG, each drawn from `rng`.
cv::Mat PhotometricAugment(const cv::Mat& image, const HomographyPairOptions& options, std::mt19937_64& rng);

class HomographyPairSampler {
 public:
  // Photos are read once (grayscale) and kept in memory; errors name the file.
  HomographyPairSampler(const std::vector<std::string>& photo_paths, const HomographyPairOptions& options,
                        unsigned seed);
  TrainingPair Sample(uint64_t index) const;
  size_t num_photos() const { return photos_.size(); }
  const std::vector<cv::Mat>& photos() const { return photos_; }

 private:
  cv::Matx33d RandomHomography(std::mt19937_64& rng) const;
  cv::Matx33d RandomTilt(std::mt19937_64& rng) const;  // Identity (no draws) without max_tilt.
  std::vector<cv::Mat> photos_;
  HomographyPairOptions options_;
  unsigned seed_;
};

// Photo files under `folder` (recursive; jpg/png/bmp/tif), sorted.
std::vector<std::string> ListPhotos(const std::string& folder);

}  // namespace cgmatch
