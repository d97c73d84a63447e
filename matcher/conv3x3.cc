#include "matcher/conv3x3.h"

#include "matcher/winograd_choice.h"

namespace cgmatch {
namespace {

// The WinogradF2x3 kernels from a [K, C, 3, 3] weight and [K] bias.
std::shared_ptr<const WinogradF2x3> MakeWinograd(const torch::Tensor& weight, const torch::Tensor& bias,
                                                 std::optional<float> negative_slope) {
  const torch::Tensor w = weight.detach().to(torch::kFloat32).contiguous();
  const torch::Tensor b = bias.detach().to(torch::kFloat32).contiguous();
  TORCH_CHECK(w.dim() == 4 && w.size(2) == 3 && w.size(3) == 3 && b.numel() == w.size(0),
              "Winograd convolution: a [K, C, 3, 3] weight and a [K] bias are needed");
  return std::make_shared<const WinogradF2x3>(w.data_ptr<float>(), b.data_ptr<float>(), static_cast<int>(w.size(1)),
                                              static_cast<int>(w.size(0)), negative_slope);
}

// A [N, C, H, W] map (any memory format) through WinogradF2x3; the result is channels-last.
torch::Tensor RunWinograd(const WinogradF2x3& conv, const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 4 && x.is_cpu() && x.scalar_type() == torch::kFloat32 && x.size(1) == conv.in(),
              "Winograd convolution: a float [N, ", conv.in(), ", H, W] CPU tensor is needed");
  const torch::Tensor nhwc = x.permute({0, 2, 3, 1}).contiguous();
  const int64_t n = x.size(0), h = x.size(2), w = x.size(3);
  torch::Tensor y = torch::empty({n, h, w, conv.out()}, torch::kFloat32);
  conv.Forward(nhwc.data_ptr<float>(), n, h, w, y.data_ptr<float>());
  return y.permute({0, 3, 1, 2});
}

}  // namespace

Conv3x3Algorithm ChooseConv3x3Algorithm(const torch::Device& device, bool leaky) {
  if (!device.is_cpu()) return Conv3x3Algorithm::kLibtorch;
  switch (ChosenWinograd()) {
    case WinogradChoice::kOnednn:
      return OnednnWinogradAvailable() ? Conv3x3Algorithm::kOnednnWinograd : Conv3x3Algorithm::kWinogradF2x3;
    case WinogradChoice::kF2x3:
      return Conv3x3Algorithm::kWinogradF2x3;
    case WinogradChoice::kNone:
      break;
  }
  return at::hasMKLDNN() && !leaky ? Conv3x3Algorithm::kLibtorchOnednnLayout : Conv3x3Algorithm::kLibtorch;
}

Conv3x3::Conv3x3(const torch::Tensor& weight, const torch::Tensor& bias, int stride,
                 std::optional<float> negative_slope, Conv3x3Algorithm algorithm)
    : algorithm_(algorithm), stride_(stride), negative_slope_(negative_slope) {
  torch::NoGradGuard no_grad;
  weight_ = weight.detach();
  bias_ = bias.defined() ? bias.detach() : torch::Tensor();
  const torch::Tensor bias_or_zero = bias_.defined() ? bias_ : torch::zeros({weight_.size(0)}, weight_.options());
  switch (algorithm) {
    case Conv3x3Algorithm::kLibtorch:
      break;
    case Conv3x3Algorithm::kLibtorchOnednnLayout:
      TORCH_CHECK(!negative_slope || *negative_slope == 0.f, "libtorch's oneDNN tensors have no leaky ReLU");
      bias_ = bias_or_zero;
      onednn_weight_ = at::mkldnn_reorder_conv2d_weight(weight_.to_mkldnn(), {1, 1}, {stride, stride}, {1, 1}, 1);
      break;
    case Conv3x3Algorithm::kWinogradF2x3:
      if (stride == 1) winograd_ = MakeWinograd(weight_, bias_or_zero, negative_slope);
      break;
    case Conv3x3Algorithm::kOnednnWinograd:
      onednn_ = std::make_shared<OnednnConv3x3>(weight_, bias_or_zero, stride, negative_slope);
      break;
  }
}

torch::Tensor Conv3x3::Activate(torch::Tensor y) const {
  if (!negative_slope_) return y;
  if (*negative_slope_ == 0.f) return torch::relu_(y);  // In place: no second map of the block's size.
  return torch::leaky_relu_(y, *negative_slope_);
}

Conv3x3Map Conv3x3::Enter(const torch::Tensor& dense) const {
  switch (algorithm_) {
    case Conv3x3Algorithm::kLibtorch:
      return {dense, {}};
    case Conv3x3Algorithm::kLibtorchOnednnLayout:
      return {dense.contiguous().to_mkldnn(), {}};
    case Conv3x3Algorithm::kWinogradF2x3:
      return {dense.contiguous(torch::MemoryFormat::ChannelsLast), {}};
    case Conv3x3Algorithm::kOnednnWinograd:
      return {{}, WrapDense(dense.to(torch::kFloat32).contiguous())};
  }
  return {};
}

torch::Tensor Conv3x3::Leave(const Conv3x3Map& x) const {
  switch (algorithm_) {
    case Conv3x3Algorithm::kLibtorch:
      return x.tensor.contiguous();
    case Conv3x3Algorithm::kLibtorchOnednnLayout:
      return x.tensor.to_dense();
    case Conv3x3Algorithm::kWinogradF2x3:
      return x.tensor.contiguous();
    case Conv3x3Algorithm::kOnednnWinograd:
      return ToDense(x.onednn);
  }
  return {};
}

Conv3x3Map Conv3x3::Forward(const Conv3x3Map& x) const {
  namespace F = torch::nn::functional;
  switch (algorithm_) {
    case Conv3x3Algorithm::kLibtorchOnednnLayout:
      return {Activate(at::mkldnn_convolution(x.tensor, onednn_weight_, bias_, {1, 1}, {stride_, stride_}, {1, 1}, 1)),
              {}};
    case Conv3x3Algorithm::kOnednnWinograd:
      return {{}, onednn_->Forward(x.onednn)};
    case Conv3x3Algorithm::kWinogradF2x3:
      if (winograd_) return {RunWinograd(*winograd_, x.tensor), {}};
      [[fallthrough]];  // Stride 2: libtorch's convolution on the channels-last map.
    case Conv3x3Algorithm::kLibtorch:
      return {Activate(F::conv2d(x.tensor, weight_, F::Conv2dFuncOptions().bias(bias_).stride(stride_).padding(1))),
              {}};
  }
  return {};
}

}  // namespace cgmatch
