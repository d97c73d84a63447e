#include "matcher/coarse_matching.h"

#include <cmath>

namespace cgmatch {

torch::Tensor ConfidenceMatrix(const torch::Tensor& feat0, const torch::Tensor& feat1,
                               const CoarseMatchingConfig& config) {
  const double scale = 1.0 / std::sqrt(static_cast<double>(feat0.size(-1)));
  const torch::Tensor sim = torch::bmm(feat0 * scale, (feat1 * scale).transpose(1, 2)) / config.temperature;
  if (config.skip_softmax) return sim;
  return torch::softmax(sim, 1) * torch::softmax(sim, 2);
}

namespace {

// True for the cells at least `b` cells away from every border of an h x w grid.
torch::Tensor InteriorCells(int64_t h, int64_t w, int64_t b, const torch::TensorOptions& options) {
  torch::Tensor ok = torch::zeros({h, w}, options.dtype(torch::kBool));
  if (h > 2 * b && w > 2 * b) ok.slice(0, b, h - b).slice(1, b, w - b).fill_(true);
  return ok.flatten();
}

}  // namespace

CoarseMatches MutualNearestMatches(const torch::Tensor& conf, int64_t h0, int64_t w0, int64_t h1, int64_t w1,
                                   const CoarseMatchingConfig& config) {
  torch::NoGradGuard no_grad;
  const int64_t b = config.border_rm;
  torch::Tensor mask = conf > config.threshold;
  mask = mask & InteriorCells(h0, w0, b, conf.options()).view({1, -1, 1}) &
         InteriorCells(h1, w1, b, conf.options()).view({1, 1, -1});
  mask = mask & (conf == std::get<0>(conf.max(2, true))) & (conf == std::get<0>(conf.max(1, true)));
  // One match per row: the first column where the mask holds.
  const auto [row_any, first_col] = mask.to(torch::kUInt8).max(2);
  const torch::Tensor nz = row_any.nonzero();  // [M, 2]: (batch, row), row-major order.
  CoarseMatches m;
  m.b_ids = nz.select(1, 0);
  m.i_ids = nz.select(1, 1);
  m.j_ids = first_col.index({m.b_ids, m.i_ids});
  m.mconf = conf.index({m.b_ids, m.i_ids, m.j_ids});
  if (config.max_matches > 0 && m.mconf.size(0) > config.max_matches) {
    const torch::Tensor keep = std::get<0>(std::get<1>(m.mconf.topk(config.max_matches)).sort());
    m.b_ids = m.b_ids.index({keep});
    m.i_ids = m.i_ids.index({keep});
    m.j_ids = m.j_ids.index({keep});
    m.mconf = m.mconf.index({keep});
  }
  return m;
}

}  // namespace cgmatch
