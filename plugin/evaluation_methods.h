// What the `evaluate` commands share: the method under test (the network or the OpenCV SIFT
// baseline) and the network's matches in the metrics' convention.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "localization/homography_evaluation.h"
#include "localization/sift_baseline.h"
#include "matcher/matcher.h"
#include "plugin/matcher_flags.h"

namespace cgmatch {

// The network for "cgmatch", nullptr for "sift".
inline std::unique_ptr<Matcher> MatcherForMethod(const std::string& method, const MatcherOptions& options) {
  if (method == "cgmatch") return std::make_unique<Matcher>(ResolveMatcherOptions(options));
  if (method != "sift") throw std::invalid_argument("--method must be cgmatch or sift");
  return nullptr;
}

// SIFT under the matcher flags: --resize_max, and --refinement patch as the control (SIFT's
// default is none whatever the weights say: the baseline is plain SIFT).
inline SiftOptions SiftOptionsFromFlags(const MatcherOptions& options) {
  SiftOptions sift;
  sift.resize_max = options.resize_max;
  sift.patch_refinement = options.refinement == "patch";
  return sift;
}

inline std::string MethodName(const std::unique_ptr<Matcher>& matcher, const SiftOptions& sift) {
  if (matcher) return matcher->Describe();
  return std::string("OpenCV SIFT + ratio 0.8") + (sift.patch_refinement ? " + patch refinement" : "");
}

// The network's matches in 0-based pixel centres (OpenCV's, and the homography metrics').
inline std::vector<PointMatch> NetworkMatchesZeroBased(const Matcher& matcher, const GrayImage& image0,
                                                       const GrayImage& image1) {
  const MatchResult r = matcher.Match(image0, image1);
  std::vector<PointMatch> matches;
  matches.reserve(r.scores.size());
  for (size_t i = 0; i < r.scores.size(); ++i) {
    matches.push_back(
        {r.keypoints0[i].x - 0.5, r.keypoints0[i].y - 0.5, r.keypoints1[i].x - 0.5, r.keypoints1[i].y - 0.5});
  }
  return matches;
}

}  // namespace cgmatch
