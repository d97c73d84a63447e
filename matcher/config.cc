#include "matcher/config.h"

#include <stdexcept>

#include "matcher/enum_names.h"

namespace cgmatch {

namespace {

constexpr NameTable<AttentionMode> kAttentionModes = {{AttentionMode::kEloftr, "eloftr"},
                                                      {AttentionMode::kBias, "bias"},
                                                      {AttentionMode::kValue, "value"},
                                                      {AttentionMode::kCga, "cga"}};
constexpr NameTable<ConfidenceVariant> kConfidenceVariants = {{ConfidenceVariant::kGlobalMean, "global_mean"},
                                                              {ConfidenceVariant::kSigmoid, "sigmoid"},
                                                              {ConfidenceVariant::kReluMean, "relu_mean"},
                                                              {ConfidenceVariant::kRowMean, "row_mean"},
                                                              {ConfidenceVariant::kLearned, "learned"}};
constexpr NameTable<SubpixelWindow> kSubpixelWindows = {{SubpixelWindow::kEloftr, "eloftr"},
                                                        {SubpixelWindow::kCentred, "centred"}};
constexpr NameTable<SubpixelFit> kSubpixelFits = {{SubpixelFit::kExpectation, "expectation"},
                                                  {SubpixelFit::kQuadratic, "quadratic"}};
constexpr NameTable<Refinement> kRefinements = {{Refinement::kNone, "none"}, {Refinement::kPatch, "patch"}};

}  // namespace

AttentionMode AttentionModeFromString(const std::string& name) {
  return EnumFromName(name, kAttentionModes, "attention mode");
}
ConfidenceVariant ConfidenceVariantFromString(const std::string& name) {
  return EnumFromName(name, kConfidenceVariants, "confidence variant");
}
SubpixelWindow SubpixelWindowFromString(const std::string& name) {
  return EnumFromName(name, kSubpixelWindows, "subpixel window");
}
SubpixelFit SubpixelFitFromString(const std::string& name) { return EnumFromName(name, kSubpixelFits, "subpixel fit"); }
Refinement RefinementFromString(const std::string& name) { return EnumFromName(name, kRefinements, "refinement"); }
std::string ToString(AttentionMode mode) { return EnumName(mode, kAttentionModes); }
std::string ToString(ConfidenceVariant variant) { return EnumName(variant, kConfidenceVariants); }
std::string ToString(SubpixelWindow window) { return EnumName(window, kSubpixelWindows); }
std::string ToString(SubpixelFit fit) { return EnumName(fit, kSubpixelFits); }
std::string ToString(Refinement refinement) { return EnumName(refinement, kRefinements); }

void MatcherConfig::Check() const {
  for (int d : backbone.block_dims) {
    if (d < 8) throw std::invalid_argument(name + ": block dims must be >= 8");
  }
  for (int n : backbone.num_blocks) {
    if (n < 1) throw std::invalid_argument(name + ": every backbone layer needs a block");
  }
  for (int d : fine.fpn_dims) {
    if (d != 0 && d < 8) throw std::invalid_argument(name + ": FPN dims must be 0 (ELoFTR's) or >= 8");
  }
  if (d_model() % coarse.nhead != 0) throw std::invalid_argument(name + ": d_model must divide into the heads");
  if (d_model() % 4 != 0) throw std::invalid_argument(name + ": RoPE needs d_model divisible by 4");
  if (coarse.agg_size0 < 1 || coarse.agg_size1 < 1) throw std::invalid_argument(name + ": aggregation sizes >= 1");
  if (fine.window != 8) throw std::invalid_argument(name + ": the fine window is 8 (the 1/8 cell)");
  if (fine.local_regress_slicedim >= fine_dim()) {
    throw std::invalid_argument(name + ": local_regress_slicedim must be below the fine dimension");
  }
  if (coarse_matching.border_rm < 0 || coarse_matching.max_matches < 0) {
    throw std::invalid_argument(name + ": border_rm and max_matches must be >= 0");
  }
}

MatcherConfig MatcherConfigByName(const std::string& name) {
  MatcherConfig config;
  config.name = name;
  if (name == "eloftr_full") {
  } else if (name == "eloftr_opt") {
    config.coarse_matching.threshold = 25;
    config.coarse_matching.skip_softmax = true;
  } else if (name == "cgmatch_full") {
    config.confidence.mode = AttentionMode::kCga;
  } else if (name == "cgmatch_tiny") {
    // Sized for training on 2 CPU cores (docs/model_card.md).
    config.backbone.block_dims = {32, 64, 128};
    config.backbone.num_blocks = {1, 2, 4};
    config.coarse.nhead = 4;
    config.coarse.num_layer_pairs = 2;
    config.confidence.mode = AttentionMode::kCga;
  } else if (name == "cgmatch_tiny_lite") {
    // cgmatch_tiny with a quarter of the fine FPN's multiply-adds (docs/speed.md).
    config = MatcherConfigByName("cgmatch_tiny");
    config.name = name;
    config.fine.fpn_dims = {64, 32};
  } else {
    std::string known;
    for (const auto& n : MatcherConfigNames()) known += (known.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown matcher config '" + name + "' (" + known + ")");
  }
  config.Check();
  return config;
}

std::vector<std::string> MatcherConfigNames() { return {"eloftr_full", "eloftr_opt", "cgmatch_full", "cgmatch_tiny", "cgmatch_tiny_lite"}; }

}  // namespace cgmatch
