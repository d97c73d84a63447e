// Every default of the matcher in one place: the official ELoFTR configurations, the
// same sizes with confidence-guided attention, and a small model for CPU training.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace cgmatch {

// Which parts of confidence-guided attention (docs/method.md §3) are on. kEloftr is plain
// ELoFTR attention; kBias scales queries by (1 + α W1); kValue rescales values by W2.
enum class AttentionMode { kEloftr, kBias, kValue, kCga };

// The confidence-map variants of the paper's ablation (docs/method.md §2).
enum class ConfidenceVariant {
  kGlobalMean,  // sigmoid(max - mean over the map), the method's choice.
  kSigmoid,     // sigmoid(max).
  kReluMean,    // ReLU(max - mean), clamped to 1.
  kRowMean,     // sigmoid(max_j S(i, j) - mean_j S(i, j)).
  kLearned,     // sigmoid(a * max + b) with learned a, b (a 1x1 conv on the map).
};

// Where the stage-2 3x3 patch sits: kEloftr, the official position (one pixel up-left), or
// kCentred on the stage-1 pixel (FineConfig::centred_subpixel_window).
enum class SubpixelWindow { kEloftr, kCentred };

// Where the sub-pixel offset comes from (FineConfig::quadratic_subpixel).
enum class SubpixelFit { kExpectation, kQuadratic };

// What runs after the network: nothing, or Lucas–Kanade on the patches (matcher/patch_refinement.h).
enum class Refinement { kNone, kPatch };

// The names used in train configs, command-line flags and weights metadata. FromString throws
// std::invalid_argument listing the names it knows.
AttentionMode AttentionModeFromString(const std::string& name);        // eloftr, bias, value, cga
ConfidenceVariant ConfidenceVariantFromString(const std::string& name);  // global_mean, sigmoid, relu_mean, row_mean, learned
SubpixelWindow SubpixelWindowFromString(const std::string& name);      // eloftr, centred
SubpixelFit SubpixelFitFromString(const std::string& name);            // expectation, quadratic
Refinement RefinementFromString(const std::string& name);              // none, patch
std::string ToString(AttentionMode mode);
std::string ToString(ConfidenceVariant variant);
std::string ToString(SubpixelWindow window);
std::string ToString(SubpixelFit fit);
std::string ToString(Refinement refinement);

struct BackboneConfig {
  std::array<int, 3> block_dims{64, 128, 256};  // Channels at 1/2, 1/4, 1/8.
  std::array<int, 3> num_blocks{2, 4, 14};      // RepVGG blocks of layer1..3 (layer0 is one block).
};

struct CoarseConfig {
  int nhead = 8;
  int num_layer_pairs = 4;  // Each pair is one self and one cross layer.
  int agg_size0 = 4;        // Query depthwise-conv stride.
  int agg_size1 = 4;        // Key/value max-pool size.
  bool rope = true;
  std::array<double, 4> npe{832, 832, 832, 832};  // RoPE scaling [train_H, train_W, test_H, test_W].
};

struct ConfidenceConfig {
  AttentionMode mode = AttentionMode::kEloftr;
  ConfidenceVariant variant = ConfidenceVariant::kGlobalMean;
  double temperature = 0;  // γ of S = f1 f2^T / γ; 0 means sqrt(C).
  double eta_init = 0;     // α = exp(η) starts at 1.
};

struct CoarseMatchingConfig {
  double threshold = 0.2;        // On the dual-softmax probability (or the raw logit with skip_softmax).
  int border_rm = 2;             // Coarse cells removed at each border.
  double temperature = 0.1;      // Dual-softmax temperature.
  bool skip_softmax = false;     // ELoFTR "opt": threshold the raw similarity.
  int max_matches = 20000;       // Highest-confidence matches kept (memory cap); 0: all.
};

struct FineConfig {
  int window = 8;                        // Stage-1 window (must be even).
  double local_regress_temperature = 10;  // Stage-2 3x3 softmax temperature.
  int local_regress_slicedim = 8;        // Last channels used by stage 2.
  // ELoFTR gathers the stage-2 3x3 patch one pixel up-left of the stage-1 pixel (docs/eloftr_spec.md
  // §7), in training too. Its correlation peaks at the true match, i.e. at the patch's corner,
  // so the expectation cannot express offsets below zero and training shrinks the stage-2
  // features instead: trained here, the model's sub-pixel offsets stayed within ±0.1 px
  // (docs/subpixel_refinement.md). Centred puts the patch on the stage-1 pixel. Off for
  // official checkpoints; weights trained with it say so in their metadata.
  bool centred_subpixel_window = false;
  // Where the sub-pixel offset comes from: ELoFTR's stage-2 expectation, or a parabola through
  // the stage-1 similarity at the stage-1 pixel and its 4 neighbours, per axis (the classic
  // correlation-peak fit; it needs no trained stage-2 features). Inference only: training
  // supervises the expectation either way.
  bool quadratic_subpixel = false;
  // Channels of the fine FPN's 1/4 and 1/2 levels; 0 keeps ELoFTR's (block dims at 1/8 and
  // 1/4). Its convolutions at these resolutions are most of a small model's training cost.
  std::array<int, 2> fpn_dims{0, 0};
};

struct MatcherConfig {
  std::string name;
  BackboneConfig backbone;
  CoarseConfig coarse;
  ConfidenceConfig confidence;
  CoarseMatchingConfig coarse_matching;
  FineConfig fine;
  int d_model() const { return backbone.block_dims[2]; }
  int fine_dim() const { return backbone.block_dims[0]; }
  int fpn_dim_quarter() const { return fine.fpn_dims[0] > 0 ? fine.fpn_dims[0] : backbone.block_dims[2]; }
  int fpn_dim_half() const { return fine.fpn_dims[1] > 0 ? fine.fpn_dims[1] : backbone.block_dims[1]; }
  void Check() const;
};

// "eloftr_full", "eloftr_opt", "cgmatch_full", "cgmatch_tiny".
MatcherConfig MatcherConfigByName(const std::string& name);
std::vector<std::string> MatcherConfigNames();

}  // namespace cgmatch
