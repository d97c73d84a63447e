#include "matcher/winograd_f2x3.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace cgmatch {
namespace {

// The direct convolution in double precision, NHWC in and out, PyTorch's [out][in][3][3] kernel.
std::vector<float> Direct(const std::vector<float>& x, const std::vector<float>& weight, const std::vector<float>& bias,
                          int n, int h, int w, int in, int out, std::optional<float> slope) {
  std::vector<float> y(static_cast<size_t>(n) * h * w * out);
  for (int i = 0; i < n; ++i) {
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        for (int o = 0; o < out; ++o) {
          double acc = bias[o];
          for (int dy = 0; dy < 3; ++dy) {
            for (int dx = 0; dx < 3; ++dx) {
              const int sy = r + dy - 1, sx = c + dx - 1;
              if (sy < 0 || sy >= h || sx < 0 || sx >= w) continue;
              for (int ch = 0; ch < in; ++ch) {
                acc += double{x[((static_cast<size_t>(i) * h + sy) * w + sx) * in + ch]} *
                       weight[((static_cast<size_t>(o) * in + ch) * 3 + dy) * 3 + dx];
              }
            }
          }
          if (slope && acc < 0) acc *= *slope;
          y[((static_cast<size_t>(i) * h + r) * w + c) * out + o] = static_cast<float>(acc);
        }
      }
    }
  }
  return y;
}

struct Case {
  int n, h, w, in, out;
  std::optional<float> slope;
};

// Odd and even sizes (partial border tiles), one-pixel maps, more output channels than the
// output transform's block of 256, and more tiles than one pass holds; ReLU, leaky ReLU, none.
TEST(WinogradF2x3, EqualsTheDirectConvolution) {
  std::mt19937 rng(3);
  std::normal_distribution<float> normal(0.f, 1.f);
  for (const Case& k : {Case{2, 7, 9, 5, 3, 0.f}, Case{1, 1, 1, 4, 6, std::nullopt}, Case{1, 12, 17, 16, 8, 0.01f},
                        Case{1, 6, 5, 300, 260, std::nullopt}, Case{1, 75, 41, 2, 3, 0.f}}) {
    std::vector<float> x(static_cast<size_t>(k.n) * k.h * k.w * k.in), weight(static_cast<size_t>(k.out) * k.in * 9),
        bias(k.out);
    for (float& v : x) v = normal(rng);
    for (float& v : weight) v = normal(rng) / std::sqrt(9.f * k.in);
    for (float& v : bias) v = normal(rng);
    const WinogradF2x3 conv(weight.data(), bias.data(), k.in, k.out, k.slope);
    std::vector<float> y(static_cast<size_t>(k.n) * k.h * k.w * k.out, std::nanf(""));
    conv.Forward(x.data(), k.n, k.h, k.w, y.data());
    const std::vector<float> reference = Direct(x, weight, bias, k.n, k.h, k.w, k.in, k.out, k.slope);
    double error = 0, scale = 0;
    for (size_t i = 0; i < y.size(); ++i) {
      error = std::max(error, std::fabs(double{y[i]} - reference[i]));  // NaN: an unwritten output.
      if (std::isnan(y[i])) error = INFINITY;
      scale = std::max(scale, std::fabs(double{reference[i]}));
    }
    EXPECT_LE(error, 1e-5 * scale) << k.n << "x" << k.h << "x" << k.w << " " << k.in << "->" << k.out;
  }
}

TEST(WinogradF2x3, RefusesEmptyChannels) {
  const std::vector<float> weight(9), bias(1);
  EXPECT_THROW(WinogradF2x3(weight.data(), bias.data(), 0, 1, std::nullopt), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
