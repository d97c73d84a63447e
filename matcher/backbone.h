// The RepVGG backbone of ELoFTR: 1/2, 1/4 and 1/8 feature maps. Blocks are built in
// training form (3x3 conv+BN, 1x1 conv+BN, identity BN) and fuse() re-parameterises them
// into one 3x3 conv with bias, exactly (docs/eloftr_spec.md §3).
#pragma once

#include <torch/torch.h>

#include <memory>

#include "matcher/config.h"
#include "matcher/conv3x3.h"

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
  // Replaces the branches by `rbr_reparam` (a 3x3 conv with bias, the same output exactly) and
  // prepares it as a Conv3x3 (conv3x3.h) with the algorithm ChooseConv3x3Algorithm picks for
  // its device; idempotent. forward() stays libtorch's dense convolution (the reference the
  // algorithms are tested against); the backbone runs conv() and keeps its activations in the
  // algorithm's layout from block to block.
  void Fuse();
  bool fused() const { return !rbr_reparam.is_empty(); }
  const Conv3x3& conv() const { return *conv_; }  // After Fuse().

 private:
  int in_, out_, stride_;
  ConvBN rbr_dense{nullptr}, rbr_1x1{nullptr};
  torch::nn::BatchNorm2d rbr_identity{nullptr};
  torch::nn::Conv2d rbr_reparam{nullptr};
  std::shared_ptr<const Conv3x3> conv_;  // rbr_reparam + ReLU, after Fuse.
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
  // After Fuse(), an image runs through every block in the layout of the blocks' Conv3x3
  // algorithm and only the three outputs come back to dense tensors (the same values up to
  // float rounding; bit for bit with libtorch's algorithms).
  BackboneFeatures forward(const torch::Tensor& image);
  void Fuse();

 private:
  RepVGGBlock layer0{nullptr};
  torch::nn::Sequential layer1{nullptr}, layer2{nullptr}, layer3{nullptr};
};
TORCH_MODULE(RepVGGBackbone);

}  // namespace cgmatch
