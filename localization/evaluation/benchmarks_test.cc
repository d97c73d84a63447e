#include "localization/evaluation/benchmarks.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "db_io/testing.h"
#include "localization/evaluation/sift_baseline.h"
#include "localization/synthetic/synthetic_scene.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

// Blurred noise: texture every matcher can localise.
cv::Mat Texture(int width, int height, unsigned seed) {
  cv::Mat noise(height, width, CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 1);
  cv::Mat texture;
  cv::GaussianBlur(noise, texture, cv::Size(0, 0), 2.0);
  cv::normalize(texture, texture, 0, 255, cv::NORM_MINMAX);
  texture.convertTo(texture, CV_8U);
  return texture;
}

// An Oxford-layout sequence of two images with their homography, and a matcher that knows it.
TEST(Benchmarks, HomographySequenceOfExactMatchesScoresFully) {
  TempDir dir;
  cv::imwrite(dir.File("img1.png"), Texture(320, 240, 1));
  cv::imwrite(dir.File("img2.png"), Texture(320, 240, 2));
  cv::imwrite(dir.File("img3.png"), Texture(320, 240, 3));
  const Matrix3 H{1.05, 0.02, 4, -0.01, 0.97, -3, 1e-5, 0, 1};
  for (const char* name : {"H1to2p", "H1to3p"}) {
    std::ofstream out(dir.File(name));
    for (double v : H) out << v << ' ';
  }
  size_t calls = 0;
  const ImagePairMatcher oracle = [&](const std::string& image0, const std::string& image1) {
    ++calls;
    EXPECT_EQ(fs::path(image0).filename(), "img1.png");
    EXPECT_TRUE(fs::exists(image1)) << image1;
    std::vector<PointMatch> matches;
    for (double y = 5; y < 235; y += 23) {
      for (double x = 5; x < 315; x += 29) {
        const auto p = ApplyHomography(H, x, y);  // Oxford's 0-based pixel centres.
        matches.push_back({HlocToColmap(x), HlocToColmap(y), HlocToColmap(p[0]), HlocToColmap(p[1])});
      }
    }
    return matches;
  };
  const HomographyBenchmark b = EvaluateHomographySequence(dir.path().string(), oracle);
  EXPECT_EQ(calls, 2u);
  EXPECT_EQ(b.image_indices, (std::vector<int>{2, 3}));
  ASSERT_EQ(b.pairs.size(), 2u);
  for (double mma : b.mean_mma) EXPECT_EQ(mma, 1.0);
  for (const auto& r : b.pairs) EXPECT_LT(r.corner_error, 0.01);
  for (double auc : b.corner_auc) EXPECT_GT(auc, 0.99);
  EXPECT_THROW(EvaluateHomographySequence(dir.File("nowhere"), oracle), std::runtime_error);
}

// ELoFTR's protocol on the synthetic ring: exact matches (and 10% outliers) give the true
// poses, under every RANSAC order.
TEST(Benchmarks, PosePairsOfProjectedMatchesGiveTheTruePoses) {
  TempDir dir;
  WriteSyntheticScene(dir.path().string(), {});
  const std::string model = dir.File("gt_model");
  SyntheticMatchOptions synthetic;
  synthetic.noise_px = 0;
  const ImagePairMatcher projected = [&](const std::string& image0, const std::string& image1) {
    const ImagePair pair{fs::path(image0).filename().string(), fs::path(image1).filename().string()};
    const std::vector<PairMatches> synthesized = SynthesizeMatches(model, {pair}, synthetic);
    std::vector<PointMatch> matches;
    for (const RawMatch& m : synthesized.at(0).matches) matches.push_back(ToColmapPointMatch(m));
    return matches;
  };
  PoseBenchmarkOptions options;
  options.model_path = model;
  options.image_path = dir.File("images");
  options.max_view_angle = 50;
  options.ransac_repeats = 3;
  size_t seen = 0;
  const PoseBenchmark b = EvaluatePosePairs(options, projected, [&](const PosePairResult&) { ++seen; });
  ASSERT_GT(b.pairs.size(), 3u);
  EXPECT_EQ(seen, b.pairs.size());
  ASSERT_EQ(b.auc_per_order.size(), 3u);
  for (const auto& p : b.pairs) {
    EXPECT_LT(p.result.PoseError(), 0.05) << p.pair.name0 << " " << p.pair.name1;
    EXPECT_GT(p.result.precision, 0.85);  // The outliers fail the epipolar test.
  }
  for (size_t t = 0; t < b.mean_auc.size(); ++t) {
    EXPECT_GT(b.mean_auc[t], 0.99);
    EXPECT_LT(b.sd_auc[t], 0.01);
  }
  options.ransac_repeats = 0;
  EXPECT_THROW(EvaluatePosePairs(options, projected), std::invalid_argument);
}

// SIFT through the warps protocol: matched where the ground truth is exact, without a bias
// (a half-pixel slip between the matcher's, the warp's and the metric's conventions would
// show as 0.5 here).
TEST(Benchmarks, WarpsOfATextureMeasureSiftWithoutBias) {
  TempDir dir;
  cv::imwrite(dir.File("photo.png"), Texture(400, 300, 4));
  const ImagePairMatcher sift = [](const std::string& a, const std::string& b) { return SiftMatches(a, b); };
  const WarpsBenchmark w = EvaluateWarps(dir.File("photo.png"), sift, dir.File("kept"));
  EXPECT_EQ(w.width, 400);
  EXPECT_EQ(w.height, 300);
  ASSERT_EQ(w.warps.size(), 4u);
  EXPECT_TRUE(fs::exists(dir.File("kept/warp3.png")));
  for (const WarpResult& r : w.warps) {
    EXPECT_GT(r.accuracy.num_matches, 50u) << r.name;
    EXPECT_LT(std::abs(r.bias_x), 0.1) << r.name;
    EXPECT_LT(std::abs(r.bias_y), 0.1) << r.name;
  }
  EXPECT_GT(w.mean_mma_half_pixel, 0.7);
  EXPECT_THROW(EvaluateWarps(dir.File("none.png"), sift), std::runtime_error);
}

TEST(Benchmarks, LocalizationFilesPerSubset) {
  TempDir dir;
  const CameraPose truth{{1, 0, 0, 0}, {0, 0, 0}};
  CameraPose close = truth, far = truth;
  close.tvec[0] = 0.1;  // 10 cm off.
  far.tvec[0] = 3;
  WritePoses(dir.File("gt.txt"), {{"a.jpg", truth}, {"b.jpg", truth}, {"c.jpg", truth}});
  WritePoses(dir.File("est.txt"), {{"a.jpg", close}, {"b.jpg", far}});
  std::ofstream(dir.File("day.txt")) << "a.jpg\nb.jpg\n";
  std::ofstream(dir.File("night.txt")) << "c.jpg\n";
  LocalizationBenchmarkOptions options;
  options.poses_path = dir.File("est.txt");
  options.gt_path = dir.File("gt.txt");
  options.subsets = {"day=" + dir.File("day.txt"), "night=" + dir.File("night.txt")};
  const auto results = EvaluateLocalizationFiles(options);
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0].name, "day");
  EXPECT_EQ(results[0].recall, (std::vector<double>{0.5, 0.5, 1.0}));
  EXPECT_EQ(results[1].num_missing, 1u);
  EXPECT_EQ(results[1].recall, (std::vector<double>{0, 0, 0}));
  options.subsets = {"day"};
  EXPECT_THROW(EvaluateLocalizationFiles(options), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
