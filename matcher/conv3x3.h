// The fused 3x3 convolutions of the inference path (padding 1, bias, an optional (leaky) ReLU),
// with the algorithm chosen once, when the model is fused, in ChooseConv3x3Algorithm: the one
// place that turns CGMATCH_WINOGRAD (winograd_choice.h) into the network's algorithm. The backbone and the
// FPN then run one chain each whatever the algorithm: Enter a dense map into the chain's
// layout, Forward through each convolution, Leave back to a dense map.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <optional>

#include "matcher/onednn_conv.h"
#include "matcher/winograd_f2x3.h"

namespace cgmatch {

enum class Conv3x3Algorithm {
  kLibtorch,              // libtorch's convolution on dense maps (not the CPU, or no oneDNN).
  kLibtorchOnednnLayout,  // libtorch's oneDNN convolution on its blocked tensors, weights reordered once (CGMATCH_WINOGRAD=0).
  kWinogradF2x3,          // Our F(2x2, 3x3) on channels-last maps for stride 1, libtorch's for stride 2 (the default).
  kOnednnWinograd,        // OnednnConv3x3: oneDNN's F(4x4, 3x3) for stride 1 (CGMATCH_WINOGRAD=onednn on avx512_core).
};

// The algorithm of a chain of convolutions on `device`: ChosenWinograd() on the CPU. libtorch
// has no leaky ReLU on its oneDNN tensors, so a chain with one (`leaky`) runs kLibtorch where
// it would otherwise run kLibtorchOnednnLayout.
Conv3x3Algorithm ChooseConv3x3Algorithm(const torch::Device& device, bool leaky);

// An activation between two convolutions of a chain, in the layout its algorithm keeps.
struct Conv3x3Map {
  torch::Tensor tensor;  // Dense, channels-last or libtorch-oneDNN, by algorithm.
  OnednnMap onednn;      // kOnednnWinograd.
};

class Conv3x3 {
 public:
  // weight [K, C, 3, 3]; bias [K] or undefined (none); `negative_slope`: ReLU (0) or leaky
  // ReLU after the bias, none when unset. The tensors are shared, not copied (the fused
  // model's own, which inference never changes); the Winograd kernels and the reordered
  // oneDNN weight are the algorithms' own copies.
  Conv3x3(const torch::Tensor& weight, const torch::Tensor& bias, int stride, std::optional<float> negative_slope,
          Conv3x3Algorithm algorithm);
  Conv3x3Algorithm algorithm() const { return algorithm_; }
  // A dense float [N, C, H, W] map into the chain's layout, and back (contiguous).
  Conv3x3Map Enter(const torch::Tensor& dense) const;
  torch::Tensor Leave(const Conv3x3Map& x) const;
  Conv3x3Map Forward(const Conv3x3Map& x) const;
  torch::Tensor ForwardDense(const torch::Tensor& dense) const { return Leave(Forward(Enter(dense))); }

 private:
  torch::Tensor Activate(torch::Tensor y) const;

  Conv3x3Algorithm algorithm_;
  int stride_;
  std::optional<float> negative_slope_;
  torch::Tensor weight_, bias_;        // Dense (kLibtorch, stride 2 of kWinogradF2x3).
  torch::Tensor onednn_weight_;        // kLibtorchOnednnLayout: the weight in oneDNN's blocked layout.
  std::shared_ptr<const OnednnConv3x3> onednn_;   // kOnednnWinograd.
  std::shared_ptr<const WinogradF2x3> winograd_;  // kWinogradF2x3, stride 1.
};

}  // namespace cgmatch
