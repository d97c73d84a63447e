#include "matcher/coarse_matching.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace cgmatch {

torch::Tensor SimilarityMatrix(const torch::Tensor& feat0, const torch::Tensor& feat1,
                               const CoarseMatchingConfig& config) {
  const double scale = 1.0 / std::sqrt(static_cast<double>(feat0.size(-1)));
  return torch::bmm(feat0 * scale, (feat1 * scale).transpose(1, 2)) / config.temperature;
}

torch::Tensor ConfidenceMatrix(const torch::Tensor& feat0, const torch::Tensor& feat1,
                               const CoarseMatchingConfig& config) {
  const torch::Tensor sim = SimilarityMatrix(feat0, feat1, config);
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

CoarseMatches Select(const CoarseMatches& m, const torch::Tensor& keep) {
  return {m.b_ids.index({keep}), m.i_ids.index({keep}), m.j_ids.index({keep}), m.mconf.index({keep})};
}

// The `max_matches` most confident (0: all), kept in their original (row-major) order.
CoarseMatches KeepTopMatches(CoarseMatches m, int64_t max_matches) {
  if (max_matches <= 0 || m.mconf.size(0) <= max_matches) return m;
  return Select(m, std::get<0>(std::get<1>(m.mconf.topk(max_matches)).sort()));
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
  return KeepTopMatches(std::move(m), config.max_matches);
}

CoarseMatches MutualNearestFromFeatures(const torch::Tensor& feat0, const torch::Tensor& feat1, int64_t h0, int64_t w0,
                                        int64_t h1, int64_t w1, const CoarseMatchingConfig& config,
                                        int64_t block_rows) {
  if (config.skip_softmax) {
    return MutualNearestMatches(SimilarityMatrix(feat0, feat1, config), h0, w0, h1, w1, config);
  }
  torch::NoGradGuard no_grad;
  const int64_t n = feat0.size(0), num_rows = feat0.size(1);
  const double scale = 1.0 / std::sqrt(static_cast<double>(feat0.size(-1)));
  const torch::Tensor f0 = feat0 * scale, f1t = (feat1 * scale).transpose(1, 2);
  // Rows [r, end) of SimilarityMatrix, computed as it computes them.
  auto block = [&](int64_t r, int64_t end) { return torch::bmm(f0.slice(1, r, end), f1t) / config.temperature; };
  std::vector<torch::Tensor> log_rows;
  torch::Tensor col_max, col_sum;
  for (int64_t r = 0; r < num_rows; r += block_rows) {
    const torch::Tensor s = block(r, std::min(r + block_rows, num_rows));
    log_rows.push_back(torch::logsumexp(s, 2));
    // Online log-sum-exp over the rows for every column.
    const torch::Tensor m = s.amax(1);
    if (!col_max.defined()) {
      col_max = m;
      col_sum = torch::exp(s - m.unsqueeze(1)).sum(1);
    } else {
      const torch::Tensor new_max = torch::maximum(col_max, m);
      col_sum = col_sum * torch::exp(col_max - new_max) + torch::exp(s - new_max.unsqueeze(1)).sum(1);
      col_max = new_max;
    }
  }
  const torch::Tensor log_row = torch::cat(log_rows, 1);        // [N, L]
  const torch::Tensor log_col = col_max + torch::log(col_sum);  // [N, S]
  std::vector<torch::Tensor> row_bests, row_values;
  torch::Tensor col_value, col_best;
  for (int64_t r = 0; r < num_rows; r += block_rows) {
    const int64_t end = std::min(r + block_rows, num_rows);
    const torch::Tensor s = block(r, end);
    const auto [best_value, best] = (2 * s - log_col.unsqueeze(1)).max(2);
    row_bests.push_back(best);
    row_values.push_back(best_value);  // 2 s(i, j*) - logZcol(j*): log P at the row's best.
    const auto [value, index] = (2 * s - log_row.slice(1, r, end).unsqueeze(2)).max(1);
    if (!col_value.defined()) {
      col_value = value;
      col_best = index;
    } else {
      // Strictly greater: on ties the earlier (lower) row wins, as argmax over all rows.
      const torch::Tensor better = value > col_value;
      col_value = torch::where(better, value, col_value);
      col_best = torch::where(better, index + r, col_best);
    }
  }
  const torch::Tensor row_best = torch::cat(row_bests, 1);  // [N, L]
  const torch::Tensor row_log_p = torch::cat(row_values, 1) - log_row;
  const torch::Tensor rows = torch::arange(num_rows, row_best.options()).expand({n, -1});
  const torch::Tensor mutual = col_best.gather(1, row_best) == rows;  // [N, L]
  const torch::Tensor ok0 = InteriorCells(h0, w0, config.border_rm, feat0.options()).view({1, -1});
  const torch::Tensor ok1 = InteriorCells(h1, w1, config.border_rm, feat0.options());
  const torch::Tensor candidates = (mutual & ok0 & ok1.index({row_best})).nonzero();  // [K, 2]
  CoarseMatches m;
  m.b_ids = candidates.select(1, 0);
  m.i_ids = candidates.select(1, 1);
  m.j_ids = row_best.index({m.b_ids, m.i_ids});
  m.mconf = torch::exp(row_log_p.index({m.b_ids, m.i_ids}));
  return KeepTopMatches(Select(m, (m.mconf > config.threshold).nonzero().squeeze(1)), config.max_matches);
}

}  // namespace cgmatch
