// Coarse matching (method.md §4, eloftr_spec.md §5): dual-softmax (or raw logits for the
// "opt" config), threshold, border removal and mutual nearest neighbours.
#pragma once

#include <torch/torch.h>

#include "matcher/config.h"

namespace cgmatch {

struct CoarseMatches {
  torch::Tensor b_ids, i_ids, j_ids;  // [M] int64: batch, image0 cell, image1 cell (row-major).
  torch::Tensor mconf;                // [M] the value of the confidence matrix at the match.
};

// The [N, L, S] confidence matrix from transformer features [N, L, C] / [N, S, C].
torch::Tensor ConfidenceMatrix(const torch::Tensor& feat0, const torch::Tensor& feat1,
                               const CoarseMatchingConfig& config);

// Thresholded, border-filtered mutual nearest neighbours of `conf` [N, L, S] on grids
// (h0, w0) and (h1, w1). Ties in a row keep the first column, as the reference.
CoarseMatches MutualNearestMatches(const torch::Tensor& conf, int64_t h0, int64_t w0, int64_t h1, int64_t w1,
                                   const CoarseMatchingConfig& config);

}  // namespace cgmatch
