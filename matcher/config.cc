#include "matcher/config.h"

#include <stdexcept>

namespace cgmatch {

AttentionMode AttentionModeFromString(const std::string& name) {
  if (name == "eloftr") return AttentionMode::kEloftr;
  if (name == "bias") return AttentionMode::kBias;
  if (name == "value") return AttentionMode::kValue;
  if (name == "cga") return AttentionMode::kCga;
  throw std::invalid_argument("unknown attention mode '" + name + "' (eloftr, bias, value, cga)");
}

std::string ToString(AttentionMode mode) {
  switch (mode) {
    case AttentionMode::kEloftr:
      return "eloftr";
    case AttentionMode::kBias:
      return "bias";
    case AttentionMode::kValue:
      return "value";
    case AttentionMode::kCga:
      return "cga";
  }
  return "?";
}

bool CentredSubpixelWindowFromString(const std::string& name) {
  if (name == "eloftr") return false;
  if (name == "centred") return true;
  throw std::invalid_argument("unknown subpixel window '" + name + "' (eloftr, centred)");
}

bool QuadraticSubpixelFromString(const std::string& name) {
  if (name == "expectation") return false;
  if (name == "quadratic") return true;
  throw std::invalid_argument("unknown subpixel method '" + name + "' (expectation, quadratic)");
}

ConfidenceVariant ConfidenceVariantFromString(const std::string& name) {
  if (name == "global_mean") return ConfidenceVariant::kGlobalMean;
  if (name == "sigmoid") return ConfidenceVariant::kSigmoid;
  if (name == "relu_mean") return ConfidenceVariant::kReluMean;
  if (name == "row_mean") return ConfidenceVariant::kRowMean;
  if (name == "learned") return ConfidenceVariant::kLearned;
  throw std::invalid_argument("unknown confidence variant '" + name +
                              "' (global_mean, sigmoid, relu_mean, row_mean, learned)");
}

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
    // Sized for training on 2 CPU cores (README: model card).
    config.backbone.block_dims = {32, 64, 128};
    config.backbone.num_blocks = {1, 2, 4};
    config.coarse.nhead = 4;
    config.coarse.num_layer_pairs = 2;
    config.confidence.mode = AttentionMode::kCga;
  } else if (name == "cgmatch_tiny_lite") {
    // cgmatch_tiny with a quarter of the fine FPN's multiply-adds (README: training step).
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
