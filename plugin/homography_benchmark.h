// The homography benchmark shared by `cgmatch evaluate homography` and training's real-image
// validation: img1 of an Oxford-style sequence (img1.png.., H1to2p..) against every later image.
#pragma once

#include <string>
#include <vector>

#include "localization/homography_evaluation.h"
#include "localization/sift_baseline.h"
#include "matcher/matcher.h"

namespace cgmatch {

struct HomographyBenchmark {
  std::vector<int> image_indices;            // k of each pair 1-k.
  std::vector<HomographyPairResult> pairs;   // Same order.
  std::vector<double> mean_mma;              // Per HomographyEvalOptions::mma_thresholds.
  std::vector<double> corner_auc;            // Per HomographyEvalOptions::auc_thresholds.
};

// Throws naming the folder when it has no img1.png or no img2.png.
void CheckHomographyDataset(const std::string& dataset);

// The network's matches, or with matcher == nullptr OpenCV SIFT's (SiftMatches with sift).
HomographyBenchmark RunHomographyBenchmark(const std::string& dataset, const Matcher* matcher,
                                           const HomographyEvalOptions& options = {},
                                           const SiftOptions& sift = {});

}  // namespace cgmatch
