// What every step of the library shares: the stage it reports progress for, the callbacks a
// caller gives (progress, warnings), and the shipped weights filled into matcher options.
// A header of its own so that the steps (pipeline.h, covisibility_step.h, retrieval_step.h,
// reconstruct.h) include it and not each other.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "db_io/colmap_database.h"
#include "db_io/pairs.h"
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

// The images a job's pairs name that the database does not hold yet (sorted, each once), and
// the pairs both of whose images it holds: the steps add the first, then match the second
// (a pair loses an image that could not be read).
std::vector<std::string> ImagesNotInDatabase(const ColmapDatabase& db, const std::vector<ImagePair>& pairs);
std::vector<ImagePair> PairsInDatabase(const ColmapDatabase& db, const std::vector<ImagePair>& pairs);

// The matcher options with the shipped weights filled in where none are given (the weights
// search path, plugin/weights_search.h); warns when the network would run with random weights.
MatcherOptions WithShippedWeights(MatcherOptions options, const StepCallbacks& callbacks = {});

}  // namespace cgmatch
