// Matching-confidence estimation (docs/method.md §2), no learnable parameters except in the
// kLearned ablation variant: Ŵ = sigmoid(max-correlation − mean) per coarse pixel.
#pragma once

#include <torch/torch.h>

#include "matcher/config.h"

namespace cgmatch {

class ConfidenceEstimatorImpl : public torch::nn::Module {
 public:
  ConfidenceEstimatorImpl(int d_model, const ConfidenceConfig& config);
  // f0: [N, C, H0, W0], f1: [N, C, H1, W1] backbone coarse features. Returns the maps
  // [N, 1, H0, W0] and [N, 1, H1, W1] in (0, 1).
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& f0, const torch::Tensor& f1);
  // The same maps, and from the same correlation its mutual nearest neighbours: cells i, j
  // where j is i's best cell (the first on a tie) and i reaches j's column maximum
  // (mutual[n][i] = j, or -1; [N, H0*W0] int64). Tied rows all reach it.
  struct MapsAndMutual {
    torch::Tensor w0, w1, mutual;
  };
  MapsAndMutual ForwardWithMutual(const torch::Tensor& f0, const torch::Tensor& f1);

 private:
  MapsAndMutual Correlate(const torch::Tensor& f0, const torch::Tensor& f1, bool mutual);
  torch::Tensor Squash(const torch::Tensor& max_corr, const torch::Tensor& mean_corr) const;
  ConfidenceConfig config_;
  double temperature_;
  torch::Tensor learned_scale, learned_bias;
};
TORCH_MODULE(ConfidenceEstimator);

}  // namespace cgmatch
