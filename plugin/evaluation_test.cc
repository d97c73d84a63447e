#include "plugin/evaluation.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

void WriteTexture(const std::string& path, unsigned seed) {
  cv::Mat noise(96, 128, CV_8U);
  cv::RNG(seed).fill(noise, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.5);
  cv::imwrite(path, noise);
}

// A benchmark may write another image under a path it used before (the warps do, for every
// photo): the network's feature cache must not give the old image's features.
TEST(EvaluatedMatcher, AFileWrittenAgainIsNotServedFromTheCache) {
  TempDir dir;
  const std::string a = dir.File("a.png"), b = dir.File("b.png");
  WriteTexture(a, 1);
  WriteTexture(b, 2);
  MatcherOptions options;
  options.threshold = 0;  // Random weights: keep every mutual neighbour.
  const EvaluatedMatcher reused = MakeEvaluatedMatcher(EvaluationMethod::kNetwork, options);
  const std::vector<PointMatch> first = reused.match(a, b);
  WriteTexture(a, 3);
  const std::vector<PointMatch> again = reused.match(a, b);
  const std::vector<PointMatch> fresh = MakeEvaluatedMatcher(EvaluationMethod::kNetwork, options).match(a, b);
  ASSERT_EQ(again.size(), fresh.size());
  for (size_t i = 0; i < fresh.size(); ++i) {
    EXPECT_EQ(again[i].x0, fresh[i].x0);
    EXPECT_EQ(again[i].y1, fresh[i].y1);
  }
  bool differs = first.size() != fresh.size();
  for (size_t i = 0; !differs && i < fresh.size(); ++i) differs = first[i].x1 != fresh[i].x1 || first[i].y1 != fresh[i].y1;
  EXPECT_TRUE(differs);  // The new image gives other matches.
  EXPECT_THROW(EvaluationMethodFromString("orb"), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
