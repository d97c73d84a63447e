#include "plugin/evaluation.h"

#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <system_error>
#include <utility>
#include <stdexcept>

#include "localization/evaluation/sift_baseline.h"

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
  // Image paths are the cache's names (the root is empty). A benchmark may write a file again
  // under the same path (the warps do): a path whose size or time changed empties the cache.
  // One caller at a time.
  struct State {
    std::mutex lock;
    std::unique_ptr<NetworkMatchSource> source;
    std::map<std::string, std::pair<std::uintmax_t, std::filesystem::file_time_type>> stamps;
  };
  auto state = std::make_shared<State>();
  out.match = [network, state, cache_bytes](const std::string& image0, const std::string& image1) {
    const std::lock_guard<std::mutex> guard(state->lock);
    for (const std::string* path : {&image0, &image1}) {
      std::error_code error;
      const auto stamp = std::make_pair(std::filesystem::file_size(*path, error), std::filesystem::last_write_time(*path, error));
      const auto [it, added] = state->stamps.emplace(*path, stamp);
      if (!added && it->second != stamp) {
        state->source.reset();
        state->stamps.clear();
        state->stamps.emplace(*path, stamp);
      }
    }
    if (!state->source) state->source = std::make_unique<NetworkMatchSource>(*network, "", cache_bytes);
    return ToPointMatches(state->source->Match({image0, image1}));
  };
  return out;
}

}  // namespace cgmatch
