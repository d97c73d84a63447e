// What every step of the library shares: the stage it reports progress for, the callbacks a
// caller gives (progress, warnings), and the shipped weights filled into matcher options.
// A header of its own so that the steps (pipeline.h, covisibility_step.h, retrieval_step.h,
// reconstruct.h) include it and not each other.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

#include "matcher/matcher.h"

namespace cgmatch {

// What a step is doing when it reports progress.
enum class PipelineStage { kReadingImages, kScoringPairs, kMatching, kLocalizing, kDescribingImages };
// "reading images", "scoring pairs", "matching", "localizing", "global descriptors"
std::string ToString(PipelineStage stage);

struct StepCallbacks {
  std::function<void(PipelineStage stage, size_t done, size_t total)> progress;
  std::function<void(const std::string& warning)> warn;
};

// The matcher options with the shipped weights filled in where none are given (the weights
// search path, plugin/weights_search.h); warns when the network would run with random weights.
MatcherOptions WithShippedWeights(MatcherOptions options, const StepCallbacks& callbacks = {});

}  // namespace cgmatch
