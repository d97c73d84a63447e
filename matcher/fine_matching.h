// Two-stage fine matching (docs/method.md §5, docs/eloftr_spec.md §7): dual-softmax + argmax between
// the 8x8 window of image0 and the 10x10 window of image1 (stage 1, pixel level), then a
// softmax expectation over a 3x3 patch of the stage-2 similarity (sub-pixel).
#pragma once

#include <torch/torch.h>

#include "matcher/config.h"

namespace cgmatch {

struct FineMatches {
  torch::Tensor mkpts0_f, mkpts1_stage1, mkpts1_f;  // [M, 2], reference convention.
  torch::Tensor conf_f;      // [M, 64, 100] stage-1 dual-softmax (training: focal loss L_f).
  torch::Tensor expectation; // [M, 2] stage-2 offset in pixels (training: L2 loss L_s).
  torch::Tensor idx_l, idx_r;  // [M] stage-1 window pixels (image0 8x8, image1 inner 8x8).
  // [M] the stage-1 dual-softmax at the chosen pixel pair: how unambiguous the stage-1 peak
  // is, which predicts the fine error (MatcherOptions::min_fine_confidence).
  torch::Tensor fine_confidence;
};

// feat_f0 [M, 64, C], feat_f1 [M, 100, C] (window pixel major, channel minor); mkpts*_c
// [M, 2] coarse points. Coordinates follow the reference: window pixel k is reported at
// the coarse point + (k - 3.5).
FineMatches MatchFine(const torch::Tensor& feat_f0, const torch::Tensor& feat_f1, const torch::Tensor& mkpts0_c,
                      const torch::Tensor& mkpts1_c, const FineConfig& config);

// Inference: the same refinement `chunk` matches at a time (each match is independent), so
// that the [M, 64, 100] stage-1 matrices exist for one chunk only; conf_f is not returned.
FineMatches MatchFineInChunks(const torch::Tensor& feat_f0, const torch::Tensor& feat_f1, const torch::Tensor& mkpts0_c,
                              const torch::Tensor& mkpts1_c, const FineConfig& config, int64_t chunk = 512);

}  // namespace cgmatch
