#include "matcher/onednn_conv.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace cgmatch {
namespace {

namespace F = torch::nn::functional;

torch::Tensor Reference(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b, int stride,
                        std::optional<float> slope) {
  torch::Tensor y = F::conv2d(x, w, F::Conv2dFuncOptions().bias(b).stride(stride).padding(1));
  return slope ? F::leaky_relu(y, F::LeakyReLUFuncOptions().negative_slope(*slope)) : y;
}

double RelativeError(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>() / b.abs().max().item<double>();
}

bool CpuHasAvx512() { return dnnl::get_effective_cpu_isa() >= dnnl::cpu_isa::avx512_core; }

// Every kind of conv the inference path runs through oneDNN, against libtorch's: both strides,
// ReLU, leaky ReLU and none, odd sizes, widths that Winograd takes (64) and that it may not (3).
TEST(OnednnConv, EqualsLibtorchsConvolution) {
  torch::manual_seed(11);
  torch::NoGradGuard no_grad;
  for (const auto& [in, out] : {std::pair{3, 5}, std::pair{64, 64}, std::pair{32, 64}}) {
    for (const int stride : {1, 2}) {
      for (const std::optional<float> slope : {std::optional<float>(0.f), std::optional<float>(0.01f),
                                               std::optional<float>()}) {
        const torch::Tensor w = torch::randn({out, in, 3, 3}) / std::sqrt(9.0 * in), b = torch::randn({out});
        const torch::Tensor x = torch::rand({2, in, 23, 37});
        const OnednnConv3x3 conv(w, b, stride, slope);
        const torch::Tensor ours = conv.Forward(x), reference = Reference(x, w, b, stride, slope);
        ASSERT_EQ(ours.sizes(), reference.sizes());
        EXPECT_LE(RelativeError(ours, reference), 1e-5)
            << in << "->" << out << " stride " << stride << " " << conv.Implementation({2, in, 23, 37});
      }
    }
  }
}

// Chained in oneDNN's layouts (what the backbone does), two convs equal the dense two; a second
// input size gets its own plan and the first is still right afterwards.
TEST(OnednnConv, ChainsInItsLayoutsAndKeepsAPlanPerInputSize) {
  torch::manual_seed(12);
  torch::NoGradGuard no_grad;
  const torch::Tensor w1 = torch::randn({64, 16, 3, 3}) / 12, b1 = torch::randn({64});
  const torch::Tensor w2 = torch::randn({64, 64, 3, 3}) / 24, b2 = torch::randn({64});
  const OnednnConv3x3 first(w1, b1, 2, 0.f), second(w2, b2, 1, 0.f);
  for (const auto& size : {std::pair{40, 56}, std::pair{17, 30}, std::pair{40, 56}}) {
    const torch::Tensor x = torch::rand({1, 16, size.first, size.second});
    const torch::Tensor ours = ToDense(second.Forward(first.Forward(WrapDense(x))));
    const torch::Tensor reference = Reference(Reference(x, w1, b1, 2, 0.f), w2, b2, 1, 0.f);
    EXPECT_LE(RelativeError(ours, reference), 1e-5) << size.first << "x" << size.second;
  }
}

// Stride-1 convs run Winograd where the CPU has oneDNN's kernels for it, and the direct kernels
// when it is switched off (CGMATCH_WINOGRAD=0) or for stride 2.
TEST(OnednnConv, RunsWinogradWhereOnednnOffersIt) {
  const torch::Tensor w = torch::randn({64, 64, 3, 3}), b = torch::zeros({64});
  const OnednnConv3x3 stride1(w, b, 1, 0.f), stride2(w, b, 2, 0.f);
  EXPECT_EQ(stride2.Implementation({1, 64, 48, 64}).find("wino"), std::string::npos);
  if (CpuHasAvx512()) {
    EXPECT_NE(stride1.Implementation({1, 64, 48, 64}).find("wino"), std::string::npos)
        << stride1.Implementation({1, 64, 48, 64});
  } else {
    EXPECT_EQ(stride1.Implementation({1, 64, 48, 64}).find("wino"), std::string::npos);
  }
  setenv("CGMATCH_WINOGRAD", "0", 1);
  const OnednnConv3x3 direct(w, b, 1, 0.f);
  const std::string implementation = direct.Implementation({1, 64, 48, 64});
  unsetenv("CGMATCH_WINOGRAD");
  EXPECT_EQ(implementation.find("wino"), std::string::npos) << implementation;
}

TEST(OnednnConv, TheWinogradChoiceComesFromTheEnvironment) {
  const std::pair<const char*, WinogradChoice> cases[] = {
      {"f2x3", WinogradChoice::kF2x3}, {"onednn", WinogradChoice::kOnednn}, {"0", WinogradChoice::kNone}};
  for (const auto& [value, choice] : cases) {
    setenv("CGMATCH_WINOGRAD", value, 1);
    EXPECT_EQ(ChosenWinograd(), choice) << value;
    EXPECT_EQ(OnednnWinogradAvailable(), choice == WinogradChoice::kOnednn && CpuHasAvx512()) << value;
  }
  setenv("CGMATCH_WINOGRAD", "fast", 1);
  EXPECT_THROW(ChosenWinograd(), std::invalid_argument);
  unsetenv("CGMATCH_WINOGRAD");
  EXPECT_EQ(ChosenWinograd(), WinogradChoice::kF2x3);
}

TEST(OnednnConv, RefusesWhatItCannotRun) {
  const OnednnConv3x3 conv(torch::randn({8, 4, 3, 3}), torch::zeros({8}), 1, std::nullopt);
  EXPECT_THROW(conv.Forward(torch::rand({1, 5, 8, 8})), c10::Error);
  EXPECT_THROW(conv.Forward(torch::rand({5, 8, 8})), c10::Error);
  EXPECT_THROW(OnednnConv3x3(torch::randn({8, 4, 1, 1}), torch::zeros({8}), 1, std::nullopt), c10::Error);
}

}  // namespace
}  // namespace cgmatch
