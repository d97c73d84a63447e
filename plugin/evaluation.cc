#include "plugin/evaluation.h"

#include <mutex>
#include <stdexcept>

#include "localization/sift_baseline.h"

namespace cgmatch {

EvaluationMethod EvaluationMethodFromString(const std::string& name) {
  if (name == "cgmatch") return EvaluationMethod::kNetwork;
  if (name == "sift") return EvaluationMethod::kSift;
  throw std::invalid_argument("--method must be cgmatch or sift");
}

std::vector<PointMatch> ToPointMatches(const MatchResult& result) {
  std::vector<PointMatch> matches;
  matches.reserve(result.scores.size());
  for (size_t i = 0; i < result.scores.size(); ++i) {
    matches.push_back({result.keypoints0[i].x, result.keypoints0[i].y, result.keypoints1[i].x, result.keypoints1[i].y});
  }
  return matches;
}

EvaluatedMatcher MakeEvaluatedMatcher(EvaluationMethod method, const MatcherOptions& options, size_t cache_bytes) {
  EvaluatedMatcher out;
  if (method == EvaluationMethod::kSift) {
    SiftOptions sift;
    sift.resize_max = options.resize_max;
    sift.patch_refinement = options.refinement == Refinement::kPatch;
    out.description = std::string("OpenCV SIFT + ratio 0.8") + (sift.patch_refinement ? " + patch refinement" : "");
    out.match = [sift](const std::string& image0, const std::string& image1) {
      return SiftMatches(image0, image1, sift);
    };
    return out;
  }
  auto network = std::make_shared<const Matcher>(options);
  out.network = network;
  out.description = network->Describe();
  // Image paths as the cache's names (the root is empty); one caller at a time per cache.
  auto source = std::make_shared<NetworkMatchSource>(*network, "", cache_bytes);
  auto lock = std::make_shared<std::mutex>();
  out.match = [network, source, lock](const std::string& image0, const std::string& image1) {
    const std::lock_guard<std::mutex> guard(*lock);
    return ToPointMatches(source->Match({image0, image1}));
  };
  return out;
}

}  // namespace cgmatch
