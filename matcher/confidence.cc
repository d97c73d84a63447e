#include "matcher/confidence.h"

#include <cmath>

namespace cgmatch {

ConfidenceEstimatorImpl::ConfidenceEstimatorImpl(int d_model, const ConfidenceConfig& config)
    : config_(config), temperature_(config.temperature > 0 ? config.temperature : std::sqrt(double(d_model))) {
  if (config.variant == ConfidenceVariant::kLearned) {
    learned_scale = register_parameter("learned_scale", torch::ones({1}));
    learned_bias = register_parameter("learned_bias", torch::zeros({1}));
  }
}

torch::Tensor ConfidenceEstimatorImpl::Squash(const torch::Tensor& max_corr, const torch::Tensor& mean_corr) const {
  switch (config_.variant) {
    case ConfidenceVariant::kGlobalMean:
      return torch::sigmoid(max_corr - max_corr.mean(-1, true));
    case ConfidenceVariant::kSigmoid:
      return torch::sigmoid(max_corr);
    case ConfidenceVariant::kReluMean:
      return torch::clamp(max_corr - max_corr.mean(-1, true), 0, 1);
    case ConfidenceVariant::kRowMean:
      return torch::sigmoid(max_corr - mean_corr);
    case ConfidenceVariant::kLearned:
      return torch::sigmoid(learned_scale * (max_corr - max_corr.mean(-1, true)) + learned_bias);
  }
  return max_corr;
}

std::pair<torch::Tensor, torch::Tensor> ConfidenceEstimatorImpl::forward(const torch::Tensor& f0, const torch::Tensor& f1) {
  const int64_t n = f0.size(0);
  const torch::Tensor a = f0.flatten(2).transpose(1, 2);  // [N, L, C]
  const torch::Tensor b = f1.flatten(2).transpose(1, 2);  // [N, S, C]
  const torch::Tensor s = torch::bmm(a, b.transpose(1, 2)) / temperature_;  // [N, L, S]
  const bool row_mean = config_.variant == ConfidenceVariant::kRowMean;
  const torch::Tensor w0 = Squash(torch::amax(s, 2), row_mean ? s.mean(2) : torch::Tensor());
  const torch::Tensor w1 = Squash(torch::amax(s, 1), row_mean ? s.mean(1) : torch::Tensor());
  return {w0.reshape({n, 1, f0.size(2), f0.size(3)}), w1.reshape({n, 1, f1.size(2), f1.size(3)})};
}

}  // namespace cgmatch
