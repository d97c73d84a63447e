#include "plugin/step.h"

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

}  // namespace cgmatch
