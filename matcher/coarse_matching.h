// Coarse matching (docs/method.md §4, docs/eloftr_spec.md §5): dual-softmax (or raw logits for the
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

// The [N, L, S] similarity <f0, f1> / (sqrt(C) sqrt(C) temperature) behind it.
torch::Tensor SimilarityMatrix(const torch::Tensor& feat0, const torch::Tensor& feat1,
                               const CoarseMatchingConfig& config);

// The same matches as MutualNearestMatches(ConfidenceMatrix(...)) without forming the
// dual-softmax matrix, or even the similarity: log P(i, j) = 2 s(i, j) - logZrow(i) - logZcol(j),
// so the row maximum of P is the argmax of 2 s - logZcol and the column maximum that of
// 2 s - logZrow. Two passes over row blocks of s, each block computed from the features
// (the matrix products are done twice; memory stays at block_rows x S).
CoarseMatches MutualNearestFromFeatures(const torch::Tensor& feat0, const torch::Tensor& feat1, int64_t h0, int64_t w0,
                                        int64_t h1, int64_t w1, const CoarseMatchingConfig& config,
                                        int64_t block_rows = 1024);

// Thresholded, border-filtered mutual nearest neighbours of `conf` [N, L, S] on grids
// (h0, w0) and (h1, w1). Ties in a row keep the first column, as the reference.
CoarseMatches MutualNearestMatches(const torch::Tensor& conf, int64_t h0, int64_t w0, int64_t h1, int64_t w1,
                                   const CoarseMatchingConfig& config);

}  // namespace cgmatch
