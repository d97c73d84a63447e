// The RepVGG backbone of ELoFTR: 1/2, 1/4 and 1/8 feature maps. Blocks are built in
// training form (3x3 conv+BN, 1x1 conv+BN, identity BN) and fuse() re-parameterises them
// into one 3x3 conv with bias, exactly (docs/eloftr_spec.md §3).
#pragma once

#include <torch/torch.h>

#include <memory>

#include "matcher/config.h"
#include "matcher/onednn_conv.h"
#include "matcher/winograd_f2x3.h"

namespace cgmatch {

class ConvBNImpl : public torch::nn::Module {
 public:
  ConvBNImpl(int in, int out, int kernel, int stride, int padding);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
};
TORCH_MODULE(ConvBN);

class RepVGGBlockImpl : public torch::nn::Module {
 public:
  RepVGGBlockImpl(int in, int out, int stride);
  torch::Tensor forward(const torch::Tensor& x);
  // Replaces the branches by `rbr_reparam` (a 3x3 conv with bias); idempotent. On the CPU the
  // fused conv is also prepared for oneDNN, and the backbone's inference path keeps its
  // activations in oneDNN's layouts from block to block:
  // - by default (ChosenWinograd, onednn_conv.h), stride-1 blocks run our Winograd F(2x2, 3x3)
  //   on NHWC maps (WinogradF2x3, the same output up to float rounding) and stride-2 blocks
  //   libtorch's conv on channels-last maps;
  // - with CGMATCH_WINOGRAD=onednn, where oneDNN has Winograd kernels (AVX-512), every block
  //   runs through OnednnConv3x3, stride-1 blocks on oneDNN's Winograd;
  // - with CGMATCH_WINOGRAD=0, through libtorch (Tensor::to_mkldnn inputs, the fused
  //   weight kept in oneDNN's blocked layout, so that no call reorders it; the output is the
  //   dense one, bit for bit).
  void Fuse();
  bool fused() const { return !rbr_reparam.is_empty(); }
  bool has_onednn() const { return onednn_ != nullptr; }
  bool has_onednn_weight() const { return onednn_weight_.defined(); }
  bool has_winograd() const { return winograd_ != nullptr; }
  // x: [N, C, H, W] in channels-last memory; returns the same kind of map.
  torch::Tensor ForwardWinograd(const torch::Tensor& x) const;
  OnednnMap ForwardOnednn(const OnednnMap& x) const { return onednn_->Forward(x); }

 private:
  int in_, out_, stride_;
  ConvBN rbr_dense{nullptr}, rbr_1x1{nullptr};
  torch::nn::BatchNorm2d rbr_identity{nullptr};
  torch::nn::Conv2d rbr_reparam{nullptr};
  std::shared_ptr<const OnednnConv3x3> onednn_;  // rbr_reparam + ReLU (after Fuse, with Winograd).
  torch::Tensor onednn_weight_;  // rbr_reparam's weight in oneDNN's layout (after Fuse, without).
  std::shared_ptr<const WinogradF2x3> winograd_;  // Stride 1, after Fuse, without oneDNN's Winograd.
};
TORCH_MODULE(RepVGGBlock);

struct BackboneFeatures {
  torch::Tensor x1;      // [N, d0, H/2, W/2]
  torch::Tensor x2;      // [N, d1, H/4, W/4]
  torch::Tensor coarse;  // [N, d2, H/8, W/8]
};

class RepVGGBackboneImpl : public torch::nn::Module {
 public:
  explicit RepVGGBackboneImpl(const BackboneConfig& config);
  // After Fuse(), a CPU image runs through every block in oneDNN's layouts and only the three
  // outputs come back to dense tensors (the same values up to float rounding).
  BackboneFeatures forward(const torch::Tensor& image);
  void Fuse();

 private:
  RepVGGBlock layer0{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr};
};
TORCH_MODULE(RepVGGBackbone);

}  // namespace cgmatch
