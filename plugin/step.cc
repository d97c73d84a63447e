#include "plugin/step.h"

#include <set>

#include "matcher/enum_names.h"
#include "plugin/weights_search.h"

namespace cgmatch {

std::string ToString(PipelineStage stage) {
  static constexpr NameTable<PipelineStage> kStages = {{PipelineStage::kReadingImages, "reading images"},
                                                       {PipelineStage::kScoringPairs, "scoring pairs"},
                                                       {PipelineStage::kMatching, "matching"},
                                                       {PipelineStage::kLocalizing, "localizing"},
                                                       {PipelineStage::kDescribingImages, "global descriptors"}};
  return EnumName(stage, kStages);
}

MatcherOptions WithShippedWeights(MatcherOptions options, const StepCallbacks& callbacks) {
  if (options.weights.empty() && (options.config.empty() || options.config == "cgmatch_tiny")) {
    options.weights = FindShippedWeights("cgmatch_tiny.safetensors");
  }
  if (options.weights.empty()) {
    if (callbacks.warn) callbacks.warn("no weights: " + (options.config.empty() ? std::string("cgmatch_tiny") : options.config) +
                        " runs with random weights (matches are meaningless)");
  }
  return options;
}

std::vector<std::string> ImagesNotInDatabase(const ColmapDatabase& db, const std::vector<ImagePair>& pairs) {
  std::set<std::string> names;
  for (const auto& p : pairs) names.insert({p.name0, p.name1});
  std::vector<std::string> missing;
  for (const auto& name : names) {
    if (!db.FindImage(name)) missing.push_back(name);
  }
  return missing;
}

std::vector<ImagePair> PairsInDatabase(const ColmapDatabase& db, const std::vector<ImagePair>& pairs) {
  std::vector<ImagePair> kept;
  for (const auto& p : pairs) {
    if (db.FindImage(p.name0) && db.FindImage(p.name1)) kept.push_back(p);
  }
  return kept;
}

}  // namespace cgmatch
