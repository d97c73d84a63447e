#include "matcher/fine_preprocess.h"

#include <functional>
#include <tuple>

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

FinePreprocessImpl::FinePreprocessImpl(const MatcherConfig& config) {
  const auto& d = config.backbone.block_dims;
  const int quarter = config.fpn_dim_quarter(), half = config.fpn_dim_half();
  layer3_outconv = register_module("layer3_outconv", Conv(d[2], quarter, 1));
  layer2_outconv = register_module("layer2_outconv", Conv(d[1], quarter, 1));
  layer2_outconv2 = register_module("layer2_outconv2", OutConv2(quarter, half));
  layer1_outconv = register_module("layer1_outconv", Conv(d[0], half, 1));
  layer1_outconv2 = register_module("layer1_outconv2", OutConv2(half, d[0]));
}

namespace {

// Rows [a, b) of Up2(src), computed from a slice of src: with one source row of margin on each
// side the slice's upsampling equals the whole map's at these rows (PyTorch's x2 bilinear reads
// source rows floor(0.5 d - 0.25) and the next, clamped at the borders).
torch::Tensor Up2Rows(const torch::Tensor& src, int64_t a, int64_t b) {
  const int64_t n = src.size(2);
  const int64_t s0 = std::max<int64_t>(0, a / 2 - 1), s1 = std::min(n, (b + 1) / 2 + 1);
  return Up2(src.slice(2, s0, s1)).slice(2, a - 2 * s0, b - 2 * s0);
}

// stack(input) for an h-row map, in strips of `strip_rows` output rows; input_rows(a, b) gives
// rows [a, b) of the stack's input. The stack is two 3x3 convs, so a strip reads two halo rows
// on each side; at the image border the convs' own zero padding is the dense one.
torch::Tensor StackInStrips(const std::function<torch::Tensor(const torch::Tensor&)>& stack, int64_t h,
                            int64_t strip_rows, const std::function<torch::Tensor(int64_t, int64_t)>& input_rows) {
  constexpr int64_t kHalo = 2;
  std::vector<torch::Tensor> strips;
  for (int64_t r0 = 0; r0 < h; r0 += strip_rows) {
    const int64_t r1 = std::min(r0 + strip_rows, h);
    const int64_t a = std::max<int64_t>(0, r0 - kHalo), b = std::min(h, r1 + kHalo);
    strips.push_back(stack(input_rows(a, b)).slice(2, r0 - a, r1 - a));
  }
  return torch::cat(strips, 2);
}

}  // namespace

torch::Tensor FinePreprocessImpl::forward(const torch::Tensor& feat_c, const torch::Tensor& x2, const torch::Tensor& x1,
                                          int64_t strip_rows) {
  const torch::Tensor c = layer3_outconv->forward(feat_c);  // 1x1: cheap at 1/8.
  if (is_training() || strip_rows <= 0) {
    const torch::Tensor quarter = layer2_outconv2->forward(layer2_outconv->forward(x2) + Up2(c));
    return layer1_outconv2->forward(layer1_outconv->forward(x1) + Up2(quarter));
  }
  // Inference: both levels in strips, so that their convolution buffers are a strip's.
  auto stack = [](torch::nn::Sequential& seq, const std::array<std::shared_ptr<const Conv3x3>, 2>& conv) {
    return [&seq, &conv](const torch::Tensor& x) {
      if (conv[0]) return conv[1]->Leave(conv[1]->Forward(conv[0]->Forward(conv[0]->Enter(x))));
      return seq->forward(x);  // Not fused.
    };
  };
  const torch::Tensor quarter = StackInStrips(stack(layer2_outconv2, conv2_), x2.size(2), strip_rows, [&](int64_t a, int64_t b) {
    return layer2_outconv->forward(x2.slice(2, a, b)) + Up2Rows(c, a, b);
  });
  return StackInStrips(stack(layer1_outconv2, conv1_), x1.size(2), strip_rows, [&](int64_t a, int64_t b) {
    return layer1_outconv->forward(x1.slice(2, a, b)) + Up2Rows(quarter, a, b);
  });
}

void FinePreprocessImpl::Fuse() {
  if (layer2_outconv2->size() != 4) return;
  FoldIntoConv(layer2_outconv2);
  FoldIntoConv(layer1_outconv2);
  replace_module("layer2_outconv2", layer2_outconv2);
  replace_module("layer1_outconv2", layer1_outconv2);
  for (const auto& [seq, conv] : {std::pair{&layer2_outconv2, &conv2_}, std::pair{&layer1_outconv2, &conv1_}}) {
    auto first = (*seq)[0]->as<torch::nn::Conv2dImpl>(), second = (*seq)[2]->as<torch::nn::Conv2dImpl>();
    const float slope = static_cast<float>((*seq)[1]->as<torch::nn::LeakyReLUImpl>()->options.negative_slope());
    const Conv3x3Algorithm algorithm = ChooseConv3x3Algorithm(first->weight.device(), /*leaky=*/true);
    (*conv)[0] = std::make_shared<const Conv3x3>(first->weight, first->bias, 1, slope, algorithm);
    (*conv)[1] = std::make_shared<const Conv3x3>(second->weight, second->bias, 1, std::nullopt, algorithm);
  }
}

namespace {

// One axis of PyTorch's bilinear x2 upsampling (align_corners false, scale given): output
// pixel d reads source 0.5 d - 0.25 (clamped at 0), between rows i0 and i1 = min(i0 + 1, n - 1).
struct LinearTaps {
  torch::Tensor i0, i1, w0, w1;
};

LinearTaps TapsOf(const torch::Tensor& dst, int64_t n_src) {
  const torch::Tensor src = (dst.to(torch::kFloat32) * 0.5f - 0.25f).clamp_min(0);
  LinearTaps t;
  t.i0 = src.to(torch::kLong).clamp(0, n_src - 1);
  t.i1 = (t.i0 + 1).clamp_max(n_src - 1);
  t.w1 = src - t.i0.to(torch::kFloat32);
  t.w0 = 1 - t.w1;
  return t;
}

}  // namespace

torch::Tensor CropUpsampledWindows(const torch::Tensor& half, const torch::Tensor& b_ids, const torch::Tensor& cells,
                                   int64_t w_c, int64_t size, int64_t pad, int64_t chunk) {
  const int64_t m = cells.size(0);
  if (chunk > 0 && m > chunk) {
    // Chunks of matches: the gathers and products below hold several [chunk, size², C]
    // temporaries instead of several [M, size², C] ones.
    std::vector<torch::Tensor> parts;
    for (int64_t i = 0; i < m; i += chunk) {
      const int64_t end = std::min(m, i + chunk);
      parts.push_back(CropUpsampledWindows(half, b_ids.slice(0, i, end), cells.slice(0, i, end), w_c, size, pad, 0));
    }
    return torch::cat(parts, 0);
  }
  const int64_t h2 = half.size(2), w2 = half.size(3);
  constexpr int64_t kStride = 8;  // Full-resolution pixels per coarse cell.
  const auto opts = torch::TensorOptions().dtype(torch::kLong).device(half.device());
  const torch::Tensor k = torch::arange(size, opts).view({1, size});
  const torch::Tensor y = (cells.div(w_c, "floor") * kStride - pad).view({-1, 1}) + k;  // [M, size] rows of F
  const torch::Tensor x = (cells.remainder(w_c) * kStride - pad).view({-1, 1}) + k;     // [M, size] columns of F
  const LinearTaps ty = TapsOf(y, h2), tx = TapsOf(x, w2);
  const torch::Tensor flat = half.flatten(2).transpose(1, 2);  // [N, h2*w2, C]
  const torch::Tensor b = b_ids.view({-1, 1});
  auto gather = [&](const torch::Tensor& row, const torch::Tensor& col) {
    const torch::Tensor index = (row.view({-1, size, 1}) * w2 + col.view({-1, 1, size})).view({-1, size * size});
    return flat.index({b, index});  // [M, size*size, C]
  };
  // Weights broadcast over the window: [M, size*size, 1], varying along rows or columns.
  auto per_row = [&](const torch::Tensor& w) { return w.view({-1, size, 1}).expand({-1, size, size}).reshape({-1, size * size, 1}); };
  auto per_col = [&](const torch::Tensor& w) { return w.view({-1, 1, size}).expand({-1, size, size}).reshape({-1, size * size, 1}); };
  // The reference kernel's order: w0y (w0x a + w1x b) + w1y (w0x c + w1x d).
  auto along_x = [&](const torch::Tensor& row) {
    return per_col(tx.w0) * gather(row, tx.i0) + per_col(tx.w1) * gather(row, tx.i1);
  };
  const torch::Tensor out = per_row(ty.w0) * along_x(ty.i0) + per_row(ty.w1) * along_x(ty.i1);
  // Pixels outside F are the reference's zero padding.
  const torch::Tensor inside = ((y >= 0) & (y < 2 * h2)).view({-1, size, 1}) & ((x >= 0) & (x < 2 * w2)).view({-1, 1, size});
  return (out * inside.view({-1, size * size, 1}).to(out.dtype())).contiguous();
}

}  // namespace cgmatch
