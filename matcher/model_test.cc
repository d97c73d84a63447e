#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "matcher/confidence.h"
#include "matcher/conv3x3.h"
#include "matcher/fine_preprocess.h"
#include "matcher/model.h"
#include "matcher/weights.h"

namespace cgmatch {
namespace {

TEST(Rope, MatchesTheDirectFormula) {
  torch::manual_seed(0);
  const int64_t h = 3, w = 5, c = 16;
  const torch::Tensor t = torch::randn({1, h, w, c});
  const std::array<double, 4> npe{832, 832, 640, 640};
  const torch::Tensor out = ApplyRope(t, npe);
  for (int64_t y = 0; y < h; ++y) {
    for (int64_t x = 0; x < w; ++x) {
      for (int64_t p = 0; p < c / 2; ++p) {
        const double pos = (p % 2 == 0) ? (y + 1) * 832.0 / 640.0 : (x + 1) * 832.0 / 640.0;
        const double theta = pos * std::exp(-static_cast<double>(p / 2) * std::log(10000.0) / (c / 4));
        const double a = t[0][y][x][2 * p].item<double>(), b = t[0][y][x][2 * p + 1].item<double>();
        // fp16 tables: about 5e-4 relative.
        EXPECT_NEAR(out[0][y][x][2 * p].item<double>(), a * std::cos(theta) - b * std::sin(theta), 2e-3);
        EXPECT_NEAR(out[0][y][x][2 * p + 1].item<double>(), b * std::cos(theta) + a * std::sin(theta), 2e-3);
      }
    }
  }
}

// Random BN statistics so that fusing has something to fold.
void RandomizeBatchNorms(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& item : module.named_buffers()) {
    if (item.key().find("running_mean") != std::string::npos) item.value().normal_(0, 0.1);
    if (item.key().find("running_var") != std::string::npos) item.value().uniform_(0.5, 2.0);
  }
  for (auto& item : module.named_parameters()) {
    if (item.key().find("bn.weight") != std::string::npos || item.key().find("identity.weight") != std::string::npos) {
      item.value().uniform_(0.5, 1.5);
    }
  }
}

TEST(Backbone, FuseGivesTheSameOutput) {
  torch::manual_seed(1);
  torch::NoGradGuard no_grad;
  BackboneConfig config;
  config.block_dims = {16, 32, 64};
  config.num_blocks = {2, 2, 2};
  RepVGGBackbone backbone(config);
  RandomizeBatchNorms(*backbone);
  backbone->eval();
  const torch::Tensor image = torch::rand({1, 1, 64, 96});
  const BackboneFeatures a = backbone->forward(image);
  EXPECT_EQ(a.x1.sizes(), (std::vector<int64_t>{1, 16, 32, 48}));
  EXPECT_EQ(a.x2.sizes(), (std::vector<int64_t>{1, 32, 16, 24}));
  EXPECT_EQ(a.coarse.sizes(), (std::vector<int64_t>{1, 64, 8, 12}));
  backbone->Fuse();
  const BackboneFeatures b = backbone->forward(image);
  const double scale = a.coarse.abs().max().item<double>();
  EXPECT_LE((a.coarse - b.coarse).abs().max().item<double>(), 1e-5 * scale);
  EXPECT_LE((a.x1 - b.x1).abs().max().item<double>(), 1e-5 * a.x1.abs().max().item<double>());
  for (const auto& item : backbone->named_parameters()) {
    EXPECT_EQ(item.key().find("rbr_dense"), std::string::npos) << item.key();
  }
}

// The fused block's Conv3x3 on each of the CPU's algorithms is the dense fused block, for both
// strides: WinogradF2x3 (the default; stride 2 through libtorch) and OnednnConv3x3
// (CGMATCH_WINOGRAD=onednn where oneDNN has Winograd kernels) up to float rounding, libtorch's
// oneDNN layout (CGMATCH_WINOGRAD=0) bit for bit; and the algorithm is the one chosen at Fuse().
TEST(Backbone, InferencePathsEqualTheDenseFusedBlock) {
  if (!at::hasMKLDNN()) GTEST_SKIP() << "this libtorch has no oneDNN";
  torch::manual_seed(2);
  torch::NoGradGuard no_grad;
  for (const std::string choice : {"f2x3", "onednn", "0"}) {
    setenv("CGMATCH_WINOGRAD", choice.c_str(), 1);
    const Conv3x3Algorithm algorithm = choice == "0"                ? Conv3x3Algorithm::kLibtorchOnednnLayout
                                       : OnednnWinogradAvailable() ? Conv3x3Algorithm::kOnednnWinograd
                                                                    : Conv3x3Algorithm::kWinogradF2x3;
    for (const int stride : {1, 2}) {
      RepVGGBlock block(8, 16, stride);
      RandomizeBatchNorms(*block);
      block->eval();
      block->Fuse();
      const torch::Tensor x = torch::rand({2, 8, 24, 40});
      const torch::Tensor dense = block->forward(x);
      ASSERT_EQ(block->conv().algorithm(), algorithm) << choice;
      const torch::Tensor chained = block->conv().ForwardDense(x);
      ASSERT_TRUE(chained.is_contiguous() && !chained.is_mkldnn());
      if (algorithm == Conv3x3Algorithm::kLibtorchOnednnLayout) {
        EXPECT_TRUE(torch::equal(dense, chained)) << "stride " << stride;
      } else {
        const double tolerance = 1e-5 * dense.abs().max().item<double>();
        EXPECT_LE((dense - chained).abs().max().item<double>(), tolerance) << choice << " stride " << stride;
      }
    }
  }
  unsetenv("CGMATCH_WINOGRAD");
}

// A leaky ReLU (the FPN's) with CGMATCH_WINOGRAD=0 runs libtorch's dense convolution, and every
// algorithm gives the dense convolution with that activation.
TEST(Conv3x3, EveryAlgorithmIsTheDenseConvolution) {
  torch::manual_seed(3);
  torch::NoGradGuard no_grad;
  setenv("CGMATCH_WINOGRAD", "0", 1);
  EXPECT_EQ(ChooseConv3x3Algorithm(torch::kCPU, /*leaky=*/true), Conv3x3Algorithm::kLibtorch);
  unsetenv("CGMATCH_WINOGRAD");
  EXPECT_EQ(ChooseConv3x3Algorithm(torch::kCPU, /*leaky=*/true), Conv3x3Algorithm::kWinogradF2x3);
  const torch::Tensor w = torch::randn({16, 8, 3, 3}), b = torch::randn({16}), x = torch::rand({1, 8, 20, 28});
  const torch::Tensor dense = torch::leaky_relu(torch::conv2d(x, w, b, 1, 1), 0.01);
  std::vector<Conv3x3Algorithm> algorithms = {Conv3x3Algorithm::kLibtorch, Conv3x3Algorithm::kWinogradF2x3};
  if (at::hasMKLDNN()) algorithms.push_back(Conv3x3Algorithm::kOnednnWinograd);  // Direct kernels without AVX-512.
  for (const Conv3x3Algorithm algorithm : algorithms) {
    const Conv3x3 conv(w, b, 1, 0.01f, algorithm);
    const double tolerance = 1e-5 * dense.abs().max().item<double>();
    EXPECT_LE((dense - conv.ForwardDense(x)).abs().max().item<double>(), tolerance) << static_cast<int>(algorithm);
  }
  EXPECT_THROW(Conv3x3(w, b, 1, 0.01f, Conv3x3Algorithm::kLibtorchOnednnLayout), c10::Error);
}

TEST(CoarseMatching, DualSoftmaxMutualNearestOnAHandCase) {
  // 3x3 grids (9 cells); only the centre cell (4) survives border removal of 1.
  CoarseMatchingConfig config;
  config.border_rm = 1;
  config.threshold = 0.01;
  torch::Tensor conf = torch::full({1, 9, 9}, 0.001);
  conf[0][4][4] = 0.9;   // Mutual best, interior: kept.
  conf[0][0][0] = 0.95;  // Mutual best but on the border: removed.
  conf[0][4][0] = 0.5;   // Not the best of its row.
  const auto m = MutualNearestMatches(conf, 3, 3, 3, 3, config);
  ASSERT_EQ(m.i_ids.size(0), 1);
  EXPECT_EQ(m.i_ids[0].item<int64_t>(), 4);
  EXPECT_EQ(m.j_ids[0].item<int64_t>(), 4);
  EXPECT_FLOAT_EQ(m.mconf[0].item<float>(), 0.9f);
  // A confidence below the threshold is dropped.
  config.threshold = 0.95;
  EXPECT_EQ(MutualNearestMatches(conf, 3, 3, 3, 3, config).i_ids.size(0), 0);
  // Dual softmax: rows and columns each sum to at most 1 and the product is symmetric in use.
  const torch::Tensor f0 = torch::randn({1, 5, 8}), f1 = torch::randn({1, 6, 8});
  const torch::Tensor p = ConfidenceMatrix(f0, f1, CoarseMatchingConfig{});
  EXPECT_LE(p.sum(2).max().item<double>(), 1 + 1e-5);
  EXPECT_LE(p.sum(1).max().item<double>(), 1 + 1e-5);
}

TEST(CoarseMatching, BlockwisePathEqualsTheDualSoftmaxMatrixPath) {
  torch::manual_seed(7);
  CoarseMatchingConfig config;
  config.threshold = 0.01;
  config.border_rm = 1;
  // Features with structure so that many mutual neighbours pass the threshold.
  const torch::Tensor base = torch::randn({1, 12 * 16, 32});
  const torch::Tensor f0 = base * 3, f1 = (base + 0.3 * torch::randn({1, 12 * 16, 32})).index_select(1, torch::randperm(12 * 16)) * 3;
  const auto a = MutualNearestMatches(ConfidenceMatrix(f0, f1, config), 12, 16, 12, 16, config);
  ASSERT_GT(a.i_ids.size(0), 50);
  // One block, and blocks of 50 rows (the last one partial) for the online log-sum-exp.
  for (const int64_t rows : {1024, 50}) {
    const auto b = MutualNearestFromFeatures(f0, f1, 12, 16, 12, 16, config, rows);
    ASSERT_TRUE(torch::equal(a.i_ids, b.i_ids)) << rows;
    ASSERT_TRUE(torch::equal(a.j_ids, b.j_ids)) << rows;
    EXPECT_LE((a.mconf - b.mconf).abs().max().item<double>(), 1e-5) << rows;
  }
}

TEST(FineMatching, SyntheticShiftHasTheKnownAnswer) {
  FineConfig config;
  const int64_t c = 64;
  torch::Tensor f0 = torch::zeros({1, 64, c}), f1 = torch::zeros({1, 100, c});
  // Stage 1: window0 pixel (x 3, y 2) matches padded window1 pixel (x 6, y 5) = inner (5, 4).
  f0[0][2 * 8 + 3][0] = 10;
  f1[0][5 * 10 + 6][0] = 10;
  // Stage 2: the patch is centred on padded (y 4, x 5); put similarity 10 one column right.
  f0[0][2 * 8 + 3][c - 8] = 1;
  f1[0][4 * 10 + 6][c - 8] = 10 * std::sqrt(8.0);
  const torch::Tensor kp0 = torch::tensor({{80.0f, 40.0f}}), kp1 = torch::tensor({{160.0f, 24.0f}});
  const FineMatches m = MatchFine(f0, f1, kp0, kp1, config);
  EXPECT_EQ(m.idx_l[0].item<int64_t>(), 2 * 8 + 3);
  EXPECT_EQ(m.idx_r[0].item<int64_t>(), 4 * 8 + 5);
  EXPECT_FLOAT_EQ(m.mkpts0_f[0][0].item<float>(), 80 + 3 - 3.5f);
  EXPECT_FLOAT_EQ(m.mkpts0_f[0][1].item<float>(), 40 + 2 - 3.5f);
  EXPECT_FLOAT_EQ(m.mkpts1_stage1[0][0].item<float>(), 160 + 5 - 3.5f);
  // softmax over 9 values, one at 10/10 = 1 and eight at 0: e/(e+8) there, 1/(e+8) elsewhere.
  // E_x = sum p dx = e/(e+8) - 1/(e+8) (the columns dx = -1 and +1 otherwise cancel).
  const double shift = (std::exp(1.0) - 1) / (std::exp(1.0) + 8);
  EXPECT_NEAR(m.expectation[0][0].item<double>(), shift, 1e-6);
  EXPECT_NEAR(m.expectation[0][1].item<double>(), 0, 1e-6);
  EXPECT_NEAR(m.mkpts1_f[0][0].item<double>(), 160 + 5 - 3.5 + shift, 1e-5);
}

TEST(FineMatching, WindowIndexWrapsLikeTheReference) {
  FineConfig config;
  torch::Tensor f0 = torch::zeros({1, 64, 64}), f1 = torch::zeros({1, 100, 64});
  // Stage-1 match at inner (0, 0) = padded (1, 1); the patch then starts at padded row/col -1 -> 9.
  f0[0][0][0] = 10;
  f1[0][1 * 10 + 1][0] = 10;
  f0[0][0][56] = 1;
  f1[0][9 * 10 + 9][56] = 10 * std::sqrt(8.0);  // Only reachable through the wrap.
  const FineMatches m = MatchFine(f0, f1, torch::zeros({1, 2}), torch::zeros({1, 2}), config);
  const double shift = (std::exp(1.0) - 1) / (std::exp(1.0) + 8);
  EXPECT_NEAR(m.expectation[0][0].item<double>(), -shift, 1e-6);
  EXPECT_NEAR(m.expectation[0][1].item<double>(), -shift, 1e-6);
}

// The centred patch is the stage-1 pixel and its 8 neighbours: a similarity peak on the
// stage-1 pixel itself gives no offset (ELoFTR's patch, one pixel up-left, puts that peak on
// its corner and answers +shift on both axes), and mass on the right neighbour moves right.
TEST(FineMatching, CentredWindowIsCentredOnTheStage1Pixel) {
  FineConfig config;
  config.centred_subpixel_window = true;
  const int64_t c = 64;
  torch::Tensor f0 = torch::zeros({1, 64, c}), f1 = torch::zeros({1, 100, c});
  // Stage 1: window0 pixel (x 3, y 2) matches padded window1 pixel (x 6, y 5) = inner (5, 4).
  f0[0][2 * 8 + 3][0] = 10;
  f1[0][5 * 10 + 6][0] = 10;
  f0[0][2 * 8 + 3][c - 8] = 1;
  f1[0][5 * 10 + 6][c - 8] = 10 * std::sqrt(8.0);
  const torch::Tensor kp = torch::zeros({1, 2});
  const double shift = (std::exp(1.0) - 1) / (std::exp(1.0) + 8);
  FineMatches m = MatchFine(f0, f1, kp, kp, config);
  EXPECT_EQ(m.idx_r[0].item<int64_t>(), 4 * 8 + 5);
  EXPECT_NEAR(m.expectation[0][0].item<double>(), 0, 1e-6);
  EXPECT_NEAR(m.expectation[0][1].item<double>(), 0, 1e-6);
  config.centred_subpixel_window = false;
  m = MatchFine(f0, f1, kp, kp, config);
  EXPECT_NEAR(m.expectation[0][0].item<double>(), shift, 1e-6);
  EXPECT_NEAR(m.expectation[0][1].item<double>(), shift, 1e-6);
  // Centred, the peak on the right neighbour (padded x 7) is one column right.
  config.centred_subpixel_window = true;
  f1[0][5 * 10 + 6][c - 8] = 0;
  f1[0][5 * 10 + 7][c - 8] = 10 * std::sqrt(8.0);
  m = MatchFine(f0, f1, kp, kp, config);
  EXPECT_NEAR(m.expectation[0][0].item<double>(), shift, 1e-6);
  EXPECT_NEAR(m.expectation[0][1].item<double>(), 0, 1e-6);
}

// A paraboloid 10 - (x - 0.3)^2 - (y + 0.2)^2 of stage-1 similarity around the stage-1 pixel:
// the quadratic fit lands on its vertex; the expectation (stage-2 features all zero) stays 0.
TEST(FineMatching, QuadraticFitFindsTheVertexOfTheStage1Similarity) {
  FineConfig config;
  config.quadratic_subpixel = true;
  const int64_t c = 64;
  torch::Tensor f0 = torch::zeros({1, 64, c}), f1 = torch::zeros({1, 100, c});
  f0[0][2 * 8 + 3][0] = 8;  // Both sides are divided by sqrt(64) = 8: similarity = f1 value.
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      f1[0][(5 + dy) * 10 + 6 + dx][0] = 8 * (10 - std::pow(dx - 0.3, 2) - std::pow(dy + 0.2, 2));
    }
  }
  const torch::Tensor kp = torch::zeros({1, 2});
  const FineMatches m = MatchFine(f0, f1, kp, kp, config);
  EXPECT_EQ(m.idx_l[0].item<int64_t>(), 2 * 8 + 3);
  EXPECT_EQ(m.idx_r[0].item<int64_t>(), 4 * 8 + 5);
  EXPECT_NEAR((m.mkpts1_f - m.mkpts1_stage1)[0][0].item<double>(), 0.3, 1e-5);
  EXPECT_NEAR((m.mkpts1_f - m.mkpts1_stage1)[0][1].item<double>(), -0.2, 1e-5);
  EXPECT_NEAR(m.expectation.abs().max().item<double>(), 0, 1e-6);
  // Without the flag the offset is the expectation.
  config.quadratic_subpixel = false;
  EXPECT_TRUE(torch::equal(MatchFine(f0, f1, kp, kp, config).mkpts1_f, m.mkpts1_stage1));
}

TEST(FineMatching, ChunksGiveTheSameMatches) {
  torch::manual_seed(6);
  const int64_t m = 7, c = 16;
  const torch::Tensor f0 = torch::randn({m, 64, c}), f1 = torch::randn({m, 100, c});
  const torch::Tensor k0 = torch::rand({m, 2}) * 100, k1 = torch::rand({m, 2}) * 100;
  FineConfig config;
  const FineMatches whole = MatchFine(f0, f1, k0, k1, config);
  const FineMatches chunked = MatchFineInChunks(f0, f1, k0, k1, config, 3);
  EXPECT_TRUE(torch::equal(chunked.mkpts0_f, whole.mkpts0_f));
  EXPECT_TRUE(torch::equal(chunked.mkpts1_stage1, whole.mkpts1_stage1));
  EXPECT_TRUE(torch::allclose(chunked.mkpts1_f, whole.mkpts1_f));
  EXPECT_TRUE(torch::equal(chunked.idx_r, whole.idx_r));
  EXPECT_TRUE(torch::equal(chunked.fine_confidence, whole.fine_confidence));
  EXPECT_FALSE(chunked.conf_f.defined());
  // The fine confidence is the stage-1 dual-softmax at the chosen pair, its largest value.
  const torch::Tensor inner = whole.conf_f.view({m, 64, 10, 10}).slice(2, 1, 9).slice(3, 1, 9).reshape({m, 64, 64});
  for (int64_t i = 0; i < m; ++i) {
    const float chosen = inner[i][whole.idx_l[i].item<int64_t>()][whole.idx_r[i].item<int64_t>()].item<float>();
    EXPECT_EQ(whole.fine_confidence[i].item<float>(), chosen);
    EXPECT_EQ(chosen, inner[i].max().item<float>());
  }
}

// The windows of the dense reference path (F.interpolate x2, zero padding, crop), written out
// with torch's own upsampling, against the windows computed without the full-resolution map.
TEST(FinePreprocess, UpsampledWindowsEqualCropsOfTheDenseUpsampledMap) {
  torch::manual_seed(3);
  const torch::Tensor half = torch::randn({2, 5, 8, 8});  // Full resolution 16 x 16: 2 x 2 cells of 8.
  const torch::Tensor dense = torch::nn::functional::interpolate(
      half, torch::nn::functional::InterpolateFuncOptions().scale_factor(std::vector<double>{2.0, 2.0})
                .mode(torch::kBilinear).align_corners(false));
  const torch::Tensor b_ids = torch::tensor({0, 1, 1, 0}, torch::kLong), cells = torch::tensor({0, 3, 1, 2}, torch::kLong);
  for (const auto& [size, pad] : {std::pair<int64_t, int64_t>{8, 0}, {10, 1}}) {
    const torch::Tensor padded = torch::nn::functional::pad(dense, torch::nn::functional::PadFuncOptions({pad, pad, pad, pad}));
    const torch::Tensor got = CropUpsampledWindows(half, b_ids, cells, 2, size, pad);
    ASSERT_EQ(got.sizes(), (std::vector<int64_t>{4, size * size, 5}));
    for (int64_t m = 0; m < 4; ++m) {
      const int64_t cell = cells[m].item<int64_t>(), top = cell / 2 * 8, left = cell % 2 * 8;
      const torch::Tensor want = padded[b_ids[m].item<int64_t>()]
                                     .slice(1, top, top + size)
                                     .slice(2, left, left + size)
                                     .flatten(1)
                                     .transpose(0, 1);
      EXPECT_LT((got[m] - want).abs().max().item<double>(), 1e-6) << "window " << m << " size " << size;
    }
    // Chunks of 3 (a full chunk and a short one) give the same windows.
    EXPECT_TRUE(torch::equal(CropUpsampledWindows(half, b_ids, cells, 2, size, pad, 3), got));
  }
}

// The strip-wise half-resolution level (eval mode) against the dense one, for strip heights
// that leave a short last strip, a strip of one row and strips narrower than the halo.
TEST(FinePreprocess, StripsEqualTheDenseMap) {
  // ELoFTR's FPN widths, and narrower ones (cgmatch_tiny_lite's kind).
  for (const std::array<int, 2> fpn_dims : {std::array<int, 2>{0, 0}, std::array<int, 2>{16, 8}}) {
    torch::manual_seed(4);
    MatcherConfig config;
    config.backbone.block_dims = {8, 16, 32};
    config.fine.fpn_dims = fpn_dims;
    FinePreprocess fpn(config);
    fpn->eval();
    torch::NoGradGuard no_grad;
    // Random BatchNorm statistics so that the folded path is exercised too.
    for (auto& buffer : fpn->buffers()) {
      if (buffer.dim() == 1 && buffer.dtype() == torch::kFloat32) buffer.uniform_(0.5, 1.5);
    }
    EXPECT_EQ(fpn->named_parameters()["layer2_outconv2.0.weight"].size(0), config.fpn_dim_quarter());
    fpn->Fuse();
    const torch::Tensor c = torch::randn({2, 32, 5, 6}), x2 = torch::randn({2, 16, 10, 12});
    const torch::Tensor x1 = torch::randn({2, 8, 20, 24});
    const torch::Tensor dense = fpn->forward(c, x2, x1, 0);
    ASSERT_EQ(dense.sizes(), (std::vector<int64_t>{2, 8, 20, 24}));
    for (int64_t rows : {1, 3, 7, 8, 19}) {
      const torch::Tensor strips = fpn->forward(c, x2, x1, rows);
      ASSERT_EQ(strips.sizes(), dense.sizes());
      EXPECT_LT((strips - dense).abs().max().item<double>(), 1e-5) << "strip rows " << rows;
    }
  }
}

// The maps with the mutual nearest neighbours are the maps without (bit for bit), and the
// neighbours are the dense correlation's argmax pairs, on more rows than one block (random
// features: no ties).
TEST(Confidence, MutualNeighboursOfTheDenseCorrelation) {
  torch::manual_seed(7);
  const torch::Tensor f0 = torch::randn({1, 16, 32, 40}), f1 = torch::randn({1, 16, 24, 30});
  ConfidenceEstimator estimator(16, ConfidenceConfig{});
  // The thread pool is sized before the first call, as the CLI and the Python module do:
  // torch's first call with its lazily sized pool sums in another order (one rounding apart).
  torch::set_num_threads(2);
  const auto [w0, w1] = estimator->forward(f0, f1);
  const auto with = estimator->ForwardWithMutual(f0, f1);
  const auto [again0, again1] = estimator->forward(f0, f1);
  EXPECT_TRUE(torch::equal(again0, w0));  // Deterministic.
  EXPECT_TRUE(torch::equal(with.w0, w0));
  EXPECT_TRUE(torch::equal(with.w1, w1));
  const torch::Tensor s = torch::bmm(f0.flatten(2).transpose(1, 2), f1.flatten(2));
  const torch::Tensor row = s.argmax(2)[0], col = s.argmax(1)[0];
  int64_t count = 0;
  for (int64_t i = 0; i < row.size(0); ++i) {
    const int64_t j = row[i].item<int64_t>();
    const bool is_mutual = col[j].item<int64_t>() == i;
    count += is_mutual;
    EXPECT_EQ(with.mutual[0][i].item<int64_t>(), is_mutual ? j : -1) << "cell " << i;
  }
  EXPECT_GT(count, 0);
}

// W = sigmoid(max-correlation - mean) written out densely, against the blockwise estimator
// on a grid of more cells than one block (40 x 32 = 1280 > 1024 rows).
TEST(Confidence, BlockwiseMapsEqualTheDenseFormula) {
  torch::manual_seed(5);
  const torch::Tensor f0 = torch::randn({1, 16, 32, 40}), f1 = torch::randn({1, 16, 32, 40});
  for (const auto variant : {ConfidenceVariant::kGlobalMean, ConfidenceVariant::kRowMean}) {
    ConfidenceConfig config;
    config.variant = variant;
    ConfidenceEstimator estimator(16, config);
    const auto [w0, w1] = estimator->forward(f0, f1);
    const torch::Tensor s = torch::bmm(f0.flatten(2).transpose(1, 2), f1.flatten(2)) / std::sqrt(16.0);
    const torch::Tensor m0 = std::get<0>(s.max(2)), m1 = std::get<0>(s.max(1));
    const bool row = variant == ConfidenceVariant::kRowMean;
    const torch::Tensor want0 = torch::sigmoid(m0 - (row ? s.mean(2) : m0.mean(-1, true)));
    const torch::Tensor want1 = torch::sigmoid(m1 - (row ? s.mean(1) : m1.mean(-1, true)));
    EXPECT_LT((w0.flatten() - want0.flatten()).abs().max().item<double>(), 1e-5);
    EXPECT_LT((w1.flatten() - want1.flatten()).abs().max().item<double>(), 1e-5);
  }
}

TEST(GuidedAttention, AlphaZeroAndUnitValuesIsPlainAttention) {
  torch::manual_seed(2);
  const torch::Tensor q = torch::randn({1, 6, 2, 4}), k = torch::randn({1, 5, 2, 4}), v = torch::randn({1, 5, 2, 4});
  const torch::Tensor plain = GuidedAttention(q, k, v, {}, {});
  const torch::Tensor guided = GuidedAttention(q, k, v, torch::ones({1, 6}), torch::ones({1, 5}));
  EXPECT_LE((plain - guided).abs().max().item<double>(), 1e-6);
}

TEST(GuidedAttention, QueryBiasIsAPerQueryTemperature) {
  torch::manual_seed(3);
  const torch::Tensor q = torch::randn({1, 6, 1, 4}), k = torch::randn({1, 5, 1, 4}), v = torch::randn({1, 5, 1, 4});
  const torch::Tensor w1 = torch::rand({1, 6}), w2 = torch::rand({1, 5});
  const double alpha = 2.5;
  const torch::Tensor tau = 1 + alpha * w1;
  const torch::Tensor out = GuidedAttention(q, k, v, tau, w2);
  // Direct, one query at a time: softmax_j(τ_i q_i·k_j / sqrt d) · (w2_j v_j).
  for (int64_t i = 0; i < 6; ++i) {
    const torch::Tensor logits = torch::mv(k[0].select(1, 0), q[0][i][0]) / 2.0 * tau[0][i];  // d = 4
    const torch::Tensor attn = torch::softmax(logits, 0);
    const torch::Tensor expected = torch::mv(v[0].select(1, 0).t(), attn * w2[0]);
    EXPECT_LE((out[0][i][0] - expected).abs().max().item<double>(), 1e-5);
  }
}

TEST(AttentionLayer, CgaWithAlphaZeroAndUnitMapsEqualsEloftr) {
  torch::manual_seed(4);
  torch::NoGradGuard no_grad;
  CoarseConfig coarse;
  coarse.nhead = 2;
  ConfidenceConfig plain_cfg, cga_cfg;
  cga_cfg.mode = AttentionMode::kCga;
  cga_cfg.eta_init = -1000;  // exp(-1000) == 0 in float: α = 0.
  AttentionLayer plain(16, coarse, plain_cfg, true), cga(16, coarse, cga_cfg, true);
  for (auto& item : plain->named_parameters()) cga->named_parameters()[item.key()].copy_(item.value());
  const torch::Tensor x = torch::randn({1, 16, 8, 12}), ones = torch::ones({1, 1, 8, 12});
  const torch::Tensor a = plain->forward(x, x, {}, {});
  const torch::Tensor b = cga->forward(x, x, ones, ones);
  EXPECT_LE((a - b).abs().max().item<double>(), 1e-6);
  EXPECT_EQ(a.sizes(), x.sizes());
}

TEST(Model, RandomWeightsRunEndToEndAndShapesHold) {
  torch::manual_seed(5);
  torch::NoGradGuard no_grad;
  CgMatchModel model(MatcherConfigByName("cgmatch_tiny"));
  model->eval();
  ForwardOptions options;
  options.keep_conf_matrix = true;
  const ModelOutput out = model->forward(torch::rand({1, 1, 96, 128}), torch::rand({1, 1, 64, 160}), options);
  EXPECT_EQ(out.w0.sizes(), (std::vector<int64_t>{1, 1, 12, 16}));
  EXPECT_EQ(out.w1.sizes(), (std::vector<int64_t>{1, 1, 8, 20}));
  EXPECT_GT(out.w0.min().item<double>(), 0);
  EXPECT_LT(out.w0.max().item<double>(), 1);
  EXPECT_EQ(out.conf_matrix.sizes(), (std::vector<int64_t>{1, 192, 160}));
  EXPECT_EQ(out.fine.mkpts1_f.size(0), out.coarse.i_ids.size(0));
  EXPECT_THROW(model->forward(torch::rand({1, 1, 90, 128}), torch::rand({1, 1, 96, 128})), std::invalid_argument);
}

TEST(Weights, SaveLoadRoundTripAndClearErrors) {
  const std::string path = (std::filesystem::temp_directory_path() / "cgmatch_weights_test.safetensors").string();
  CgMatchModel a(MatcherConfigByName("cgmatch_tiny")), b(MatcherConfigByName("cgmatch_tiny"));
  SaveWeights(*a, path);
  LoadWeights(*b, path);
  for (const auto& item : a->named_parameters()) {
    EXPECT_TRUE(torch::equal(item.value(), b->named_parameters()[item.key()])) << item.key();
  }
  SafetensorsFile file = ReadSafetensors(path);
  file.tensors["backbone.layer0.rbr_dense.conv.weight"].shape = {1};
  file.tensors["backbone.layer0.rbr_dense.conv.weight"].data.resize(4);
  try {
    LoadWeights(*b, file, "w");
    FAIL();
  } catch (const SafetensorsError& e) {
    EXPECT_NE(std::string(e.what()).find("tensor 'backbone.layer0.rbr_dense.conv.weight' has shape [1]"), std::string::npos)
        << e.what();
  }
  // An ELoFTR checkpoint has no η: a CGA model keeps its initial η, plain tensors are required.
  file = ReadSafetensors(path);
  file.tensors.erase("loftr_coarse.layers.0.cga_eta");
  EXPECT_EQ(LoadWeights(*b, file, "w").kept_initial, (std::vector<std::string>{"loftr_coarse.layers.0.cga_eta"}));
  file.tensors.erase("fine_preprocess.layer3_outconv.weight");
  EXPECT_THROW(LoadWeights(*b, file, "w"), SafetensorsError);
  // NaN weights were loaded and matched nothing, exit 0.
  file = ReadSafetensors(path);
  auto& weight = file.tensors["backbone.layer0.rbr_dense.conv.weight"];
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(weight.data.data(), &nan, sizeof(nan));
  try {
    LoadWeights(*b, file, "w");
    FAIL();
  } catch (const SafetensorsError& e) {
    EXPECT_EQ(std::string(e.what()), "w: tensor 'backbone.layer0.rbr_dense.conv.weight' holds NaN or infinite values");
  }
  std::filesystem::remove(path);
}

TEST(Weights, KeepInitialPrefixesLoadTheRestIntoAResizedModule) {
  // cgmatch_tiny weights into cgmatch_tiny_lite (narrower FPN): the FPN keeps its random
  // initialisation, every other tensor is the file's; without the prefix the shapes are refused.
  const std::string path = (std::filesystem::temp_directory_path() / "cgmatch_keep_initial_test.safetensors").string();
  torch::manual_seed(1);
  CgMatchModel tiny(MatcherConfigByName("cgmatch_tiny"));
  SaveWeights(*tiny, path);
  torch::manual_seed(2);
  CgMatchModel lite(MatcherConfigByName("cgmatch_tiny_lite"));
  const torch::Tensor fpn_before = lite->named_parameters()["fine_preprocess.layer1_outconv.weight"].clone();
  EXPECT_THROW(LoadWeights(*lite, path), SafetensorsError);
  const LoadReport report = LoadWeights(*lite, ReadSafetensors(path), path, false, {"fine_preprocess."});
  EXPECT_FALSE(report.kept_initial.empty());
  for (const auto& name : report.kept_initial) EXPECT_EQ(name.rfind("fine_preprocess.", 0), 0u) << name;
  EXPECT_TRUE(torch::equal(lite->named_parameters()["fine_preprocess.layer1_outconv.weight"], fpn_before));
  for (const auto& item : lite->named_parameters()) {
    if (item.key().rfind("fine_preprocess.", 0) == 0) continue;
    EXPECT_TRUE(torch::equal(item.value(), tiny->named_parameters()[item.key()])) << item.key();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace cgmatch
