// Self-supervised training pairs from photos (shared/docs/method.md, training issue):
// a random crop, a random homography (rotation, scale, shear, perspective, translation)
// and photometric augmentation. Deterministic: sample k of a seed is always the same pair.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "matcher/training/train_config.h"

namespace cgmatch {

struct TrainingPair {
  cv::Mat image0, image1;  // CV_32F in [0, 1], height x width.
  cv::Matx33d H;           // image0 pixel -> image1 pixel (0-based pixel centres).
};

class HomographyPairSampler {
 public:
  // Photos are read once (grayscale) and kept in memory; errors name the file.
  HomographyPairSampler(const std::vector<std::string>& photo_paths, const HomographyPairOptions& options,
                        unsigned seed);
  TrainingPair Sample(uint64_t index) const;
  size_t num_photos() const { return photos_.size(); }

 private:
  cv::Matx33d RandomHomography(std::mt19937_64& rng) const;
  cv::Mat Augment(const cv::Mat& image, std::mt19937_64& rng) const;
  std::vector<cv::Mat> photos_;
  HomographyPairOptions options_;
  unsigned seed_;
};

// Photo files under `folder` (recursive; jpg/png/bmp/tif), sorted.
std::vector<std::string> ListPhotos(const std::string& folder);

}  // namespace cgmatch
