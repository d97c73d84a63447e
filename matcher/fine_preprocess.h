// Fine preprocessing (eloftr_spec.md §6): an FPN that fuses the transformer output with
// the 1/4 and 1/2 backbone maps up to full resolution, and the window crops around the
// coarse matches (8x8 in image0, 10x10 with a 1-pixel zero border in image1).
#pragma once

#include <torch/torch.h>

#include "matcher/config.h"

namespace cgmatch {

class FinePreprocessImpl : public torch::nn::Module {
 public:
  explicit FinePreprocessImpl(const BackboneConfig& config);
  // feat_c: transformer output / sqrt(C) as [N, C, H/8, W/8]; x2, x1 from the backbone.
  // Returns the full-resolution fine map [N, d0, H, W].
  torch::Tensor forward(const torch::Tensor& feat_c, const torch::Tensor& x2, const torch::Tensor& x1);
  // Folds the two BatchNorms into the preceding bias-free convs (inference only).
  void Fuse();

 private:
  torch::nn::Conv2d layer3_outconv{nullptr}, layer2_outconv{nullptr}, layer1_outconv{nullptr};
  torch::nn::Sequential layer2_outconv2{nullptr}, layer1_outconv2{nullptr};
};
TORCH_MODULE(FinePreprocess);

// Windows of `fine` [N, C, H, W] at coarse cells `cells` (row-major on a w_c-wide grid):
// size x size pixels starting at (8r - pad, 8c - pad), zero outside. Returns [M, size*size, C].
torch::Tensor CropWindows(const torch::Tensor& fine, const torch::Tensor& b_ids, const torch::Tensor& cells,
                          int64_t w_c, int64_t size, int64_t pad);

}  // namespace cgmatch
