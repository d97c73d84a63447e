// Fine preprocessing (docs/eloftr_spec.md §6): an FPN that fuses the transformer output with
// the 1/4 and 1/2 backbone maps up to full resolution, and the window crops around the
// coarse matches (8x8 in image0, 10x10 with a 1-pixel zero border in image1).
#pragma once

#include <torch/torch.h>

#include <array>
#include <memory>

#include "matcher/config.h"
#include "matcher/conv3x3.h"

namespace cgmatch {

class FinePreprocessImpl : public torch::nn::Module {
 public:
  explicit FinePreprocessImpl(const MatcherConfig& config);
  // feat_c: transformer output / sqrt(C) as [N, C, H/8, W/8]; x2, x1 from the backbone.
  // Returns the fine map at half resolution [N, d0, H/2, W/2]: the reference's last step, a
  // bilinear x2 upsampling to full resolution, is applied only at the pixels of the fine
  // windows (CropUpsampledWindows), which saves the two largest tensors of the pipeline.
  // In eval mode the 1/4 and 1/2 levels run in horizontal strips of `strip_rows` output rows
  // (each with the halo its two 3x3 convs and the x2 upsampling need), so that their
  // convolution buffers are a strip's, not the image's; the result is the dense one (after
  // Fuse(), the strips' convs are Conv3x3's algorithm, conv3x3.h: the same up to float
  // rounding). 0: dense.
  torch::Tensor forward(const torch::Tensor& feat_c, const torch::Tensor& x2, const torch::Tensor& x1,
                        int64_t strip_rows = kStripRows);
  static constexpr int64_t kStripRows = 32;
  // Folds the two BatchNorms into the preceding bias-free convs and prepares the 3x3 convs as
  // Conv3x3 chains (inference only).
  void Fuse();

 private:
  torch::nn::Conv2d layer3_outconv{nullptr}, layer2_outconv{nullptr}, layer1_outconv{nullptr};
  torch::nn::Sequential layer2_outconv2{nullptr}, layer1_outconv2{nullptr};
  // The two 3x3 convs of layer2_outconv2 and layer1_outconv2 as one chain each (after Fuse).
  std::array<std::shared_ptr<const Conv3x3>, 2> conv2_, conv1_;
};
TORCH_MODULE(FinePreprocess);

// Windows of the full-resolution fine map F = bilinear_x2(half) (align_corners false, as the
// reference's F.interpolate) at coarse cells `cells` (row-major on a w_c-wide grid): size x size
// pixels starting at (8r - pad, 8c - pad) of F, zero outside F. F itself is never formed.
// `half` is [N, C, H/2, W/2]; returns [M, size*size, C], computed `chunk` matches at a time
// (0: all at once).
torch::Tensor CropUpsampledWindows(const torch::Tensor& half, const torch::Tensor& b_ids, const torch::Tensor& cells,
                                   int64_t w_c, int64_t size, int64_t pad, int64_t chunk = 512);

}  // namespace cgmatch
