#include "matcher/matcher.h"

#include <gtest/gtest.h>

#include <random>

namespace cgmatch {
namespace {

GrayImage RandomImage(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  GrayImage image{w, h, std::vector<uint8_t>(static_cast<size_t>(w) * h)};
  for (auto& p : image.pixels) p = static_cast<uint8_t>(rng() % 256);
  return image;
}

TEST(Matcher, NetworkInputSizeIsMultipleOf32WithinResizeMax) {
  EXPECT_EQ(NetworkInputSize(640, 480, 1024), (std::pair<int64_t, int64_t>(640, 480)));
  EXPECT_EQ(NetworkInputSize(3072, 2048, 1024), (std::pair<int64_t, int64_t>(1024, 672)));
  EXPECT_EQ(NetworkInputSize(101, 75, 0), (std::pair<int64_t, int64_t>(96, 64)));
  EXPECT_EQ(NetworkInputSize(20, 20, 1024), (std::pair<int64_t, int64_t>(32, 32)));
}

TEST(Matcher, RandomWeightsRunEndToEndOnOddSizes) {
  MatcherOptions options;
  options.threshold = 0;  // Random weights give low confidences: keep every mutual neighbour.
  Matcher matcher(options);
  const GrayImage a = RandomImage(203, 157, 1), b = RandomImage(170, 250, 2);
  const MatchResult r = matcher.Match(a, b);
  EXPECT_GT(r.keypoints0.size(), 0u);
  ASSERT_EQ(r.keypoints0.size(), r.keypoints1.size());
  ASSERT_EQ(r.scores.size(), r.keypoints0.size());
  for (size_t i = 0; i < r.keypoints0.size(); ++i) {
    EXPECT_GE(r.keypoints0[i].x, 0);
    EXPECT_LE(r.keypoints0[i].x, 203);
    EXPECT_LE(r.keypoints0[i].y, 157);
    EXPECT_LE(r.keypoints1[i].x, 170);
    EXPECT_LE(r.keypoints1[i].y, 250);
  }
  // 203x157 -> 192x128 network input -> 24x16 coarse cells.
  EXPECT_EQ(r.confidence0.width, 24);
  EXPECT_EQ(r.confidence0.height, 16);
  EXPECT_EQ(r.confidence0.values.size(), 24u * 16u);
  EXPECT_GT(matcher.StageMilliseconds().count("transformer"), 0u);
  EXPECT_THROW(matcher.Extract(GrayImage{10, 10, {}}), std::invalid_argument);
}

TEST(Matcher, CachedFeaturesGiveTheSameMatches) {
  MatcherOptions options;
  options.threshold = 0;
  Matcher matcher(options);
  const GrayImage a = RandomImage(128, 96, 3), b = RandomImage(128, 96, 4);
  const auto fa = matcher.Extract(a), fb = matcher.Extract(b);
  EXPECT_GT(fa->NumBytes(), 0u);
  const MatchResult x = matcher.Match(*fa, *fb), y = matcher.Match(a, b);
  ASSERT_EQ(x.keypoints0.size(), y.keypoints0.size());
  for (size_t i = 0; i < x.keypoints0.size(); ++i) EXPECT_EQ(x.keypoints1[i].x, y.keypoints1[i].x);
}

}  // namespace
}  // namespace cgmatch
