// Training pairs rendered from random piecewise-planar scenes (scene_renderer.h): two
// views of the same boxes with a real baseline, so the pair has parallax, occlusion and
// partial overlap that no homography has. Deterministic: sample k of a seed is always the
// same pair. Ground truth comes from the depth maps (supervision.h, WarpByDepth). A share
// (data.indoor_fraction) are rooms instead (indoor_scenes.h).
#pragma once

#include <vector>

#include "matcher/rendering/homography_pairs.h"

namespace cgmatch {

class RenderedPairSampler {
 public:
  // Textures are random crops of `photos` (CV_32F); the size and photometric
  // augmentation come from `options`.
  RenderedPairSampler(const std::vector<cv::Mat>& photos, const HomographyPairOptions& options, unsigned seed);
  TrainingPair Sample(uint64_t index) const;

 private:
  TrainingPair SampleIndoor(std::mt19937_64& rng) const;  // A room (data.indoor_fraction).
  const std::vector<cv::Mat>& photos_;
  HomographyPairOptions options_;
  unsigned seed_;
};

}  // namespace cgmatch
