// The whole matcher as named parts (backbone, confidence, coarse transformer, coarse
// matching, fine preprocessing, fine matching) with the official parameter names, so a
// converted ELoFTR checkpoint loads one-to-one.
#pragma once

#include <torch/torch.h>

#include <map>
#include <string>

#include "matcher/backbone.h"
#include "matcher/coarse_matching.h"
#include "matcher/coarse_transformer.h"
#include "matcher/confidence.h"
#include "matcher/config.h"
#include "matcher/fine_matching.h"
#include "matcher/fine_preprocess.h"

namespace cgmatch {

// Milliseconds per stage of the forward passes so far (cgmatch bench), and by how many MiB
// each stage raised the process's peak RSS: the stage that sets the peak is the one to shrink.
struct StageTimes {
  std::map<std::string, double> ms;
  std::map<std::string, double> peak_raise_mb;
};

struct ModelOutput {
  BackboneFeatures features0, features1;
  torch::Tensor w0, w1;              // Confidence maps [N, 1, h, w] (undefined when not computed).
  torch::Tensor feat_c0, feat_c1;    // Transformer outputs [N, L, C].
  torch::Tensor conf_matrix;         // [N, L, S] (kept only when requested).
  CoarseMatches coarse;
  torch::Tensor mkpts0_c, mkpts1_c;  // [M, 2] coarse points (network-input pixels).
  FineMatches fine;                  // Final points in the reference convention.
};

struct ForwardOptions {
  bool keep_conf_matrix = false;  // Training and parity tests need it; inference does not.
  bool confidence_maps = false;   // Compute the maps even when the attention does not use them.
  StageTimes* times = nullptr;
  // Training: refine these coarse matches (e.g. the ground truth) instead of the predicted
  // ones, as ELoFTR supervises its fine stage on ground-truth coarse matches.
  const CoarseMatches* forced_matches = nullptr;
};

class CgMatchModelImpl : public torch::nn::Module {
 public:
  explicit CgMatchModelImpl(const MatcherConfig& config);
  // image0/image1: [N, 1, H, W] gray in [0, 1], H and W multiples of 32.
  ModelOutput forward(const torch::Tensor& image0, const torch::Tensor& image1, const ForwardOptions& options = {});
  // The per-image part (cacheable across the pairs of a job) and the per-pair rest.
  BackboneFeatures ExtractFeatures(const torch::Tensor& image);
  ModelOutput MatchFeatures(const BackboneFeatures& f0, const BackboneFeatures& f1, int64_t image0_height,
                            const ForwardOptions& options = {});
  // MatchFeatures in its two steps, FineStage(CoarseStage(...)): the coarse matches
  // (confidence, transformer, mutual nearest cells), then the fine stage on them, so that
  // candidates can be ranked by their coarse matches and only the winner refined.
  ModelOutput CoarseStage(const BackboneFeatures& f0, const BackboneFeatures& f1, int64_t image0_height,
                          const ForwardOptions& options = {});
  void FineStage(ModelOutput* out, const ForwardOptions& options = {});
  // W1, W2 of the pair ([N, 1, H/8, W/8] each, the maps MatchFeatures' attention uses) and
  // their correlation's mutual nearest neighbours: a co-visibility score's inputs.
  ConfidenceEstimatorImpl::MapsAndMutual CovisibilityMaps(const BackboneFeatures& f0, const BackboneFeatures& f1);
  // Inference form: fused RepVGG and folded BNs (exact up to rounding).
  void Fuse();
  const MatcherConfig& config() const { return config_; }
  CoarseTransformer transformer() const { return loftr_coarse; }

 private:
  MatcherConfig config_;
  RepVGGBackbone backbone{nullptr};
  ConfidenceEstimator confidence{nullptr};
  CoarseTransformer loftr_coarse{nullptr};
  FinePreprocess fine_preprocess{nullptr};
};
TORCH_MODULE(CgMatchModel);

}  // namespace cgmatch
