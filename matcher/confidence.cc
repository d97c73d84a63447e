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
  const MapsAndMutual out = Correlate(f0, f1, false);
  return {out.w0, out.w1};
}

ConfidenceEstimatorImpl::MapsAndMutual ConfidenceEstimatorImpl::ForwardWithMutual(const torch::Tensor& f0,
                                                                                  const torch::Tensor& f1) {
  return Correlate(f0, f1, true);
}

ConfidenceEstimatorImpl::MapsAndMutual ConfidenceEstimatorImpl::Correlate(const torch::Tensor& f0, const torch::Tensor& f1,
                                                                          bool mutual) {
  const int64_t n = f0.size(0);
  const torch::Tensor a = f0.flatten(2).transpose(1, 2);                  // [N, L, C]
  const torch::Tensor bt = f1.flatten(2) / temperature_;                  // [N, C, S]
  const bool row_mean = config_.variant == ConfidenceVariant::kRowMean;
  // Row blocks of the correlation [N, L, S]: its row and column maxima (and means) without
  // forming it (at 832 x 832 it would be 10816^2 floats); with `mutual`, each row's argmax
  // too, the maxima computed as without it.
  constexpr int64_t kBlockRows = 1024;
  const int64_t rows = a.size(1);
  std::vector<torch::Tensor> row_max, row_arg, row_sum;
  torch::Tensor col_max, col_sum;
  for (int64_t r = 0; r < rows; r += kBlockRows) {
    const torch::Tensor s = torch::bmm(a.slice(1, r, std::min(r + kBlockRows, rows)), bt);
    row_max.push_back(torch::amax(s, 2));
    if (mutual) row_arg.push_back(s.argmax(2));
    const torch::Tensor m = torch::amax(s, 1);
    col_max = col_max.defined() ? torch::maximum(col_max, m) : m;
    if (row_mean) {
      row_sum.push_back(s.sum(2));
      col_sum = col_sum.defined() ? col_sum + s.sum(1) : s.sum(1);
    }
  }
  const double num_cols = static_cast<double>(bt.size(2)), num_rows = static_cast<double>(rows);
  const torch::Tensor w0 = Squash(torch::cat(row_max, 1), row_mean ? torch::cat(row_sum, 1) / num_cols : torch::Tensor());
  const torch::Tensor w1 = Squash(col_max, row_mean ? col_sum / num_rows : torch::Tensor());
  MapsAndMutual out{w0.reshape({n, 1, f0.size(2), f0.size(3)}), w1.reshape({n, 1, f1.size(2), f1.size(3)}), {}};
  if (mutual) {
    // i and j are mutual nearest neighbours when i's best cell is j and i reaches j's column
    // maximum: the value of i's row maximum is j's column maximum.
    const torch::Tensor best = torch::cat(row_arg, 1);                       // [N, L]
    const torch::Tensor reaches = torch::cat(row_max, 1) == col_max.gather(1, best);
    out.mutual = torch::where(reaches, best, torch::full_like(best, -1));
  }
  return out;
}

}  // namespace cgmatch
