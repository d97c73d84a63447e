#include "matcher/fine_preprocess.h"

namespace cgmatch {
namespace F = torch::nn::functional;

namespace {

torch::nn::Conv2d Conv(int in, int out, int kernel, bool bias = false) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, kernel).padding(kernel / 2).bias(bias));
}

torch::Tensor Up2(const torch::Tensor& x) {
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .scale_factor(std::vector<double>{2.0, 2.0})
                               .mode(torch::kBilinear)
                               .align_corners(false));
}

// Sequential(conv3x3, BN, LeakyReLU, conv3x3) with the reference's child indices 0, 1, 3.
torch::nn::Sequential OutConv2(int channels, int out) {
  return torch::nn::Sequential(Conv(channels, channels, 3), torch::nn::BatchNorm2d(channels),
                               torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.01)),
                               Conv(channels, out, 3));
}

// conv (no bias) followed by BN  ->  one conv with bias.
void FoldIntoConv(torch::nn::Sequential& seq) {
  torch::NoGradGuard no_grad;
  auto conv = seq[0]->as<torch::nn::Conv2dImpl>();
  auto bn = seq[1]->as<torch::nn::BatchNorm2dImpl>();
  const torch::Tensor t = bn->weight / torch::sqrt(bn->running_var + bn->options.eps());
  auto fused = Conv(static_cast<int>(conv->options.in_channels()), static_cast<int>(conv->options.out_channels()), 3, true);
  fused->weight.copy_(conv->weight * t.reshape({-1, 1, 1, 1}));
  fused->bias.copy_(bn->bias - bn->running_mean * t);
  torch::nn::Sequential folded(fused, torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.01)),
                               torch::nn::Conv2d(std::dynamic_pointer_cast<torch::nn::Conv2dImpl>(seq->ptr(3))));
  seq = folded;
}

}  // namespace

FinePreprocessImpl::FinePreprocessImpl(const BackboneConfig& config) {
  const auto& d = config.block_dims;
  layer3_outconv = register_module("layer3_outconv", Conv(d[2], d[2], 1));
  layer2_outconv = register_module("layer2_outconv", Conv(d[1], d[2], 1));
  layer2_outconv2 = register_module("layer2_outconv2", OutConv2(d[2], d[1]));
  layer1_outconv = register_module("layer1_outconv", Conv(d[0], d[1], 1));
  layer1_outconv2 = register_module("layer1_outconv2", OutConv2(d[1], d[0]));
}

torch::Tensor FinePreprocessImpl::forward(const torch::Tensor& feat_c, const torch::Tensor& x2, const torch::Tensor& x1) {
  const torch::Tensor c = Up2(layer3_outconv->forward(feat_c));
  const torch::Tensor y2 = Up2(layer2_outconv2->forward(layer2_outconv->forward(x2) + c));
  return Up2(layer1_outconv2->forward(layer1_outconv->forward(x1) + y2));
}

void FinePreprocessImpl::Fuse() {
  if (layer2_outconv2->size() != 4) return;
  FoldIntoConv(layer2_outconv2);
  FoldIntoConv(layer1_outconv2);
  replace_module("layer2_outconv2", layer2_outconv2);
  replace_module("layer1_outconv2", layer1_outconv2);
}

torch::Tensor CropWindows(const torch::Tensor& fine, const torch::Tensor& b_ids, const torch::Tensor& cells,
                          int64_t w_c, int64_t size, int64_t pad) {
  const int64_t c = fine.size(1), stride = 8;
  const torch::Tensor padded = pad > 0 ? F::pad(fine, F::PadFuncOptions({pad, pad, pad, pad})) : fine;
  const int64_t wp = padded.size(3);
  const auto opts = torch::TensorOptions().dtype(torch::kLong).device(fine.device());
  // Top-left corner of each window in the padded map, then every pixel of the window.
  const torch::Tensor top = cells.div(w_c, "floor") * stride, left = cells.remainder(w_c) * stride;
  const torch::Tensor ky = torch::arange(size, opts).view({1, size, 1}), kx = torch::arange(size, opts).view({1, 1, size});
  const torch::Tensor pixel = ((top.view({-1, 1, 1}) + ky) * wp + left.view({-1, 1, 1}) + kx).view({-1, size * size});
  const torch::Tensor flat = padded.flatten(2).transpose(1, 2);  // [N, hp*wp, C]
  return flat.index({b_ids.view({-1, 1}), pixel}).view({-1, size * size, c});
}

}  // namespace cgmatch
