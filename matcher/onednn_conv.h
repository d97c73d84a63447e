// 3x3 convolutions (padding 1, bias, optional (leaky) ReLU) of the inference path run by oneDNN
// directly instead of through libtorch: where oneDNN offers its Winograd F(4x4, 3x3) kernels
// (stride 1, avx512_core) they run, otherwise its direct kernels (which libtorch would also
// pick). libtorch always asks oneDNN for the direct algorithm; Winograd does 4x fewer
// multiply-adds at the same float error (docs/speed.md, "oneDNN's Winograd").
#pragma once

#include <torch/torch.h>

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <oneapi/dnnl/dnnl.hpp>

#include "matcher/winograd_choice.h"

namespace cgmatch {

// A [N, C, H, W] float map in whatever layout the convolution that wrote it chose.
struct OnednnMap {
  dnnl::memory memory;
  torch::Tensor owner;  // The storage (libtorch's allocator) or the wrapped tensor.
};

// Wraps a contiguous float [N, C, H, W] CPU tensor (no copy).
OnednnMap WrapDense(const torch::Tensor& dense);
// A new dense [N, C, H, W] tensor with the map's values.
torch::Tensor ToDense(const OnednnMap& map);

class OnednnConv3x3 {
 public:
  // weight [K, C, 3, 3], bias [K]; `negative_slope`: ReLU (0) or leaky ReLU after the bias, none
  // when unset. The tensors are shared, not copied: they must not change afterwards.
  OnednnConv3x3(const torch::Tensor& weight, const torch::Tensor& bias, int stride,
                std::optional<float> negative_slope);
  OnednnMap Forward(const OnednnMap& x) const;
  torch::Tensor Forward(const torch::Tensor& dense) const { return ToDense(Forward(WrapDense(dense))); }
  // oneDNN's name of the kernel that runs on an input of these dims, e.g. "jit_wino_4x3:avx512_core".
  std::string Implementation(const dnnl::memory::dims& src_dims) const;

 private:
  struct Plan;
  const Plan& PlanFor(const dnnl::memory::dims& src_dims) const;
  OnednnMap ReorderWeights(const dnnl::memory::desc& desc) const;

  int64_t out_, in_;
  int stride_;
  std::optional<float> negative_slope_;
  torch::Tensor weight_, bias_;  // Dense oihw / x copies, the source of every plan's reorder.
  mutable std::mutex mutex_;
  mutable std::map<dnnl::memory::dims, std::shared_ptr<const Plan>> plans_;  // By input dims.
  mutable std::vector<OnednnMap> weights_;  // In each layout a plan needed.
};

}  // namespace cgmatch
