#include "matcher/backbone.h"

namespace cgmatch {
namespace F = torch::nn::functional;

ConvBNImpl::ConvBNImpl(int in, int out, int kernel, int stride, int padding) {
  conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, kernel)
                                                      .stride(stride)
                                                      .padding(padding)
                                                      .bias(false)));
  bn = register_module("bn", torch::nn::BatchNorm2d(out));
}

torch::Tensor ConvBNImpl::forward(const torch::Tensor& x) { return bn->forward(conv->forward(x)); }

RepVGGBlockImpl::RepVGGBlockImpl(int in, int out, int stride) : in_(in), out_(out), stride_(stride) {
  if (in == out && stride == 1) rbr_identity = register_module("rbr_identity", torch::nn::BatchNorm2d(out));
  rbr_dense = register_module("rbr_dense", ConvBN(in, out, 3, stride, 1));
  rbr_1x1 = register_module("rbr_1x1", ConvBN(in, out, 1, stride, 0));
}

torch::Tensor RepVGGBlockImpl::forward(const torch::Tensor& x) {
  if (fused()) return torch::relu(rbr_reparam->forward(x));  // The dense reference of conv().
  torch::Tensor y = rbr_dense->forward(x) + rbr_1x1->forward(x);
  if (!rbr_identity.is_empty()) y = y + rbr_identity->forward(x);
  return torch::relu(y);
}

namespace {

// Kernel and bias of a BN applied to a bias-free conv with `kernel` (eval statistics).
std::pair<torch::Tensor, torch::Tensor> FoldBatchNorm(const torch::Tensor& kernel, const torch::nn::BatchNorm2d& bn) {
  const auto& o = bn->options;
  // The reference's operation order (RepVGG's _fuse_bn_tensor), so the fused weights agree bit for bit.
  const torch::Tensor std = torch::sqrt(bn->running_var + o.eps());
  const torch::Tensor t = bn->weight / std;
  return {kernel * t.reshape({-1, 1, 1, 1}), bn->bias - bn->running_mean * bn->weight / std};
}

}  // namespace

void RepVGGBlockImpl::Fuse() {
  if (fused()) return;
  torch::NoGradGuard no_grad;
  auto [k3, b3] = FoldBatchNorm(rbr_dense->conv->weight, rbr_dense->bn);
  auto [k1, b1] = FoldBatchNorm(rbr_1x1->conv->weight, rbr_1x1->bn);
  // The 1x1 tap lands on the centre of the 3x3 window, for stride 2 as well.
  torch::Tensor kernel = k3 + F::pad(k1, F::PadFuncOptions({1, 1, 1, 1}));
  torch::Tensor bias = b3 + b1;
  if (!rbr_identity.is_empty()) {
    torch::Tensor id = torch::zeros({out_, in_, 3, 3}, kernel.options());
    for (int i = 0; i < out_; ++i) id[i][i][1][1] = 1.0;
    auto [kid, bid] = FoldBatchNorm(id, rbr_identity);
    kernel = kernel + kid;
    bias = bias + bid;
    unregister_module("rbr_identity");
    rbr_identity = nullptr;
  }
  unregister_module("rbr_dense");
  unregister_module("rbr_1x1");
  rbr_dense = nullptr;
  rbr_1x1 = nullptr;
  rbr_reparam = register_module(
      "rbr_reparam", torch::nn::Conv2d(torch::nn::Conv2dOptions(in_, out_, 3).stride(stride_).padding(1).bias(true)));
  rbr_reparam->weight.copy_(kernel);
  rbr_reparam->bias.copy_(bias);
  conv_ = std::make_shared<const Conv3x3>(rbr_reparam->weight, rbr_reparam->bias, stride_, 0.f,
                                          ChooseConv3x3Algorithm(kernel.device(), /*leaky=*/false));
}

RepVGGBackboneImpl::RepVGGBackboneImpl(const BackboneConfig& config) {
  const auto& d = config.block_dims;
  layer0 = register_module("layer0", RepVGGBlock(1, d[0], 2));
  auto make_layer = [&](int in, int out, int blocks, int stride) {
    torch::nn::Sequential seq;
    for (int i = 0; i < blocks; ++i) seq->push_back(RepVGGBlock(i == 0 ? in : out, out, i == 0 ? stride : 1));
    return seq;
  };
  layer1 = register_module("layer1", make_layer(d[0], d[0], config.num_blocks[0], 1));
  layer2 = register_module("layer2", make_layer(d[0], d[1], config.num_blocks[1], 2));
  layer3 = register_module("layer3", make_layer(d[1], d[2], config.num_blocks[2], 2));
}

BackboneFeatures RepVGGBackboneImpl::forward(const torch::Tensor& image) {
  BackboneFeatures f;
  if (!layer0->fused() || is_training()) {
    f.x1 = layer1->forward(layer0->forward(image));
    f.x2 = layer2->forward(f.x1);
    f.coarse = layer3->forward(f.x2);
    return f;
  }
  // Fused: every block in the layout of the algorithm chosen at Fuse(), only the three
  // outputs back to dense maps.
  const Conv3x3& first = layer0->conv();
  auto run = [](const torch::nn::Sequential& layer, Conv3x3Map x) {
    for (const auto& child : layer->children()) x = child->as<RepVGGBlockImpl>()->conv().Forward(x);
    return x;
  };
  const Conv3x3Map x1 = run(layer1, first.Forward(first.Enter(image)));
  const Conv3x3Map x2 = run(layer2, x1);
  f.coarse = first.Leave(run(layer3, x2));
  f.x1 = first.Leave(x1);
  f.x2 = first.Leave(x2);
  return f;
}

void RepVGGBackboneImpl::Fuse() {
  layer0->Fuse();
  for (auto* layer : {&layer1, &layer2, &layer3}) {
    for (auto& child : (*layer)->children()) child->as<RepVGGBlockImpl>()->Fuse();
  }
}

}  // namespace cgmatch
