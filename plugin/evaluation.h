// The matchers that `cgmatch evaluate` and training's real-image validation compare, as the
// ImagePairMatcher the benchmarks take (localization/evaluation/benchmarks.h, which holds the protocols
// and their result structs): the network, or the OpenCV SIFT baseline.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "localization/evaluation/benchmarks.h"
#include "matcher/matcher.h"
#include "plugin/network_match_source.h"

namespace cgmatch {

enum class EvaluationMethod { kNetwork, kSift };

// "cgmatch" or "sift"; throws std::invalid_argument otherwise.
EvaluationMethod EvaluationMethodFromString(const std::string& name);

struct EvaluatedMatcher {
  std::string description;                 // Matcher::Describe(), or the SIFT baseline's name.
  std::shared_ptr<const Matcher> network;  // Null for SIFT.
  ImagePairMatcher match;
};

// The network with `options` (weights as given: the caller fills in the shipped ones) and a
// feature cache of cache_bytes, so each image's backbone runs once while its pairs are near
// each other. SIFT takes options.resize_max, and options.refinement == kPatch as the control
// (SIFT's default is none whatever the weights say: the baseline is plain SIFT).
EvaluatedMatcher MakeEvaluatedMatcher(EvaluationMethod method, const MatcherOptions& options,
                                      size_t cache_bytes = kDefaultFeatureCacheBytes);

// The network's matches in the benchmarks' convention (PointMatch, COLMAP pixels).
std::vector<PointMatch> ToPointMatches(const MatchResult& result);

}  // namespace cgmatch
