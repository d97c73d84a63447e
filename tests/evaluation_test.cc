// The benchmarks of `cgmatch evaluate` on real data through the library (plugin/evaluation.h,
// localization/evaluation/benchmarks.h), asserted on their result structs: the network with the shipped
// and lite weights and the SIFT baseline on graf and fountain-P11.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "db_io/testing.h"
#include "plugin/evaluation.h"
#include "plugin/pipeline.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

using testing::TempDir;

const std::string kWeights = std::string(CGMATCH_SOURCE_DIR) + "/weights/";

MatcherOptions Weights(const std::string& file) {
  MatcherOptions options;
  options.weights = kWeights + file;
  return options;
}

TEST(Evaluation, LiteWeightsRunWithTheConfigTheirMetadataNames) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  const EvaluatedMatcher lite = MakeEvaluatedMatcher(EvaluationMethod::kNetwork, Weights("cgmatch_tiny_lite.safetensors"));
  EXPECT_EQ(lite.network->config().name, "cgmatch_tiny_lite");
  const HomographyBenchmark b = EvaluateHomographySequence(shared_dir, lite.match);
  ASSERT_EQ(b.pairs.size(), 5u);
  EXPECT_GT(b.mean_mma[2], 0.33);  // MMA@3; measured 0.362 (docs/model_card.md).
  MatcherOptions wrong = Weights("cgmatch_tiny_lite.safetensors");
  wrong.config = "cgmatch_tiny";
  EXPECT_THROW(MakeEvaluatedMatcher(EvaluationMethod::kNetwork, wrong), std::invalid_argument);
}

TEST(Evaluation, SiftHomographyOnGraf) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  const HomographyBenchmark b =
      EvaluateHomographySequence(shared_dir, MakeEvaluatedMatcher(EvaluationMethod::kSift, {}).match);
  EXPECT_EQ(b.image_indices, (std::vector<int>{2, 3, 4, 5, 6}));
  // SIFT's MMA@3 on graf measured 0.405.
  EXPECT_GT(b.mean_mma[2], 0.3);
  EXPECT_LT(b.mean_mma[2], 0.5);
}

// Known affine warps of graf's first image. Measured with the shipped weights: mean MMA@0.5
// 0.424 with ELoFTR's expectation (stage-2 offsets within ~0.03 px of the pixel grid), 0.673
// with the quadratic fit, 0.889 with the quadratic fit and patch refinement (the shipped file's
// default); SIFT 0.909, 0.943 with the same refinement (docs/subpixel_refinement.md).
TEST(Evaluation, WarpsMeasureSubpixelAccuracy) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  const std::string image = shared_dir + "/img1.png";
  auto warps = [&](EvaluationMethod method, const MatcherOptions& options) {
    const EvaluatedMatcher m = MakeEvaluatedMatcher(method, options);
    return EvaluateWarps(image, m.match);
  };
  MatcherOptions expectation = Weights("cgmatch_tiny.safetensors");
  expectation.subpixel = SubpixelFit::kExpectation;
  expectation.refinement = Refinement::kNone;
  MatcherOptions quadratic = expectation;
  quadratic.subpixel = SubpixelFit::kQuadratic;
  const WarpsBenchmark e = warps(EvaluationMethod::kNetwork, expectation);
  const WarpsBenchmark q = warps(EvaluationMethod::kNetwork, quadratic);
  const WarpsBenchmark shipped = warps(EvaluationMethod::kNetwork, Weights("cgmatch_tiny.safetensors"));
  ASSERT_EQ(e.warps.size(), 4u);
  EXPECT_EQ(e.warps[1].name, "shift 0.5,0.5");
  EXPECT_GT(e.mean_mma_half_pixel, 0.3);
  EXPECT_LT(e.warps[0].median_off_grid, 0.1);  // The expectation barely leaves the grid.
  EXPECT_GT(q.mean_mma_half_pixel, e.mean_mma_half_pixel + 0.1);
  // The half-pixel shift: on the grid every match is ~0.7 px off; the fit moves them.
  EXPECT_GT(q.warps[1].accuracy.mma[1], 0.5);
  EXPECT_GT(shipped.mean_mma_half_pixel, q.mean_mma_half_pixel + 0.1);
  for (const WarpResult& w : shipped.warps) {
    EXPECT_LT(std::abs(w.bias_x), 0.1) << w.name;
    EXPECT_LT(std::abs(w.bias_y), 0.1) << w.name;
  }
  const WarpsBenchmark sift = warps(EvaluationMethod::kSift, {});
  EXPECT_GT(sift.mean_mma_half_pixel, 0.8);
  // SIFT localises without a grid: its median signed error on a pure shift is near zero.
  EXPECT_LT(std::abs(sift.warps[0].bias_x), 0.1);
  EXPECT_LT(std::abs(sift.warps[0].bias_y), 0.1);
  MatcherOptions refined;
  refined.refinement = Refinement::kPatch;
  const EvaluatedMatcher sift_refined = MakeEvaluatedMatcher(EvaluationMethod::kSift, refined);
  EXPECT_EQ(sift_refined.description, "OpenCV SIFT + ratio 0.8 + patch refinement");
  EXPECT_GT(EvaluateWarps(image, sift_refined.match).mean_mma_half_pixel, sift.mean_mma_half_pixel + 0.01);
}

TEST(Evaluation, PosePairsOnFountain) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  TempDir dir;
  std::ofstream(dir.File("pairs.txt")) << "0000.jpg 0001.jpg\n0004.jpg 0005.jpg\n";
  PoseBenchmarkOptions options;
  options.model_path = shared_dir + "/colmap_gt_model";
  options.image_path = shared_dir + "/images";
  options.pairs_path = dir.File("pairs.txt");
  options.resize_max = 1024;
  for (const EvaluationMethod method : {EvaluationMethod::kSift, EvaluationMethod::kNetwork}) {
    MatcherOptions matcher = Weights("cgmatch_tiny.safetensors");
    const PoseBenchmark b = EvaluatePosePairs(options, MakeEvaluatedMatcher(method, matcher).match);
    ASSERT_EQ(b.pairs.size(), 2u);
    EXPECT_EQ(b.pairs[1].pair.name0, "0004.jpg");
    // Measured: both methods' pose errors on these neighbours are below 0.3 degrees.
    for (const PosePairResult& p : b.pairs) EXPECT_LT(p.result.PoseError(), 1.0) << p.pair.name0;
    EXPECT_GT(b.mean_auc[0], 0.8);
    EXPECT_GT(b.mean_precision, 0.9);
  }
}

}  // namespace
}  // namespace cgmatch
