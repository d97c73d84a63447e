// Winograd F(2x2, 3x3) for the stride-1, padding-1 3x3 convolutions of the inference path on
// CPUs where oneDNN has no Winograd kernels (AVX2): 16 multiply-adds per 2x2 outputs and input
// channel instead of 36, as 16 matrix products (oneDNN's sgemm) between an input and an output
// transform. Torch-free; maps are NHWC floats.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

namespace cgmatch {

class WinogradF2x3 {
 public:
  // weight: [out][in][3][3] (PyTorch's layout), bias: [out]; `negative_slope`: ReLU (0) or leaky
  // ReLU after the bias, none when unset.
  WinogradF2x3(const float* weight, const float* bias, int in, int out, std::optional<float> negative_slope);
  // x: [n][h][w][in] -> y: [n][h][w][out] (y must not overlap x).
  void Forward(const float* x, int64_t n, int64_t h, int64_t w, float* y) const;
  int in() const { return in_; }
  int out() const { return out_; }

 private:
  int in_, out_;
  std::optional<float> negative_slope_;
  std::vector<float> u_;     // [16][in][out]: G g Gᵀ of every kernel.
  std::vector<float> bias_;  // [out]
};

}  // namespace cgmatch
