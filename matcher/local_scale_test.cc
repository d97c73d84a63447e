#include "matcher/local_scale.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace cgmatch {
namespace {

// A grid of first-image points every 8 px and their images under x -> s R x + t, with
// `outliers` of them replaced by random second-image points.
void Grid(double scale, double angle, int outliers, std::vector<Point2f>* k0, std::vector<Point2f>* k1) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> anywhere(0, 640);
  k0->clear(), k1->clear();
  for (int y = 4; y < 480; y += 8) {
    for (int x = 4; x < 640; x += 8) {
      k0->push_back({static_cast<float>(x), static_cast<float>(y)});
      const double c = std::cos(angle), s = std::sin(angle);
      k1->push_back({static_cast<float>(scale * (c * x - s * y) + 17), static_cast<float>(scale * (s * x + c * y) - 5)});
    }
  }
  for (int i = 0; i < outliers; ++i) (*k1)[rng() % k1->size()] = {anywhere(rng), anywhere(rng)};
}

TEST(LocalScale, ARotatedPairAtScaleOneLooksOnScale) {
  std::vector<Point2f> k0, k1;
  Grid(1.0, 0.4, 600, &k0, &k1);  // 4800 points, an eighth of them wrong.
  const LocalScaleStats s = LocalScalesOf(k0, k1);
  EXPECT_EQ(s.num_matches, 4800);
  EXPECT_NEAR(s.median_log2_ratio, 0, 1e-3);
  EXPECT_GT(s.agreement, 0.7);
  EXPECT_FALSE(LooksOffScale(s));
}

TEST(LocalScale, AZoomIsMeasuredAndLooksOffScale) {
  std::vector<Point2f> k0, k1;
  for (double zoom : {0.5, 1.6}) {
    Grid(zoom, -0.3, 300, &k0, &k1);
    const LocalScaleStats s = LocalScalesOf(k0, k1);
    EXPECT_NEAR(s.median_log2_ratio, std::log2(zoom), 1e-3) << zoom;
    EXPECT_GT(s.agreement, 0.7);
    EXPECT_TRUE(LooksOffScale(s)) << zoom;
  }
  Grid(1.2, 0, 0, &k0, &k1);  // Inside the tolerance.
  EXPECT_FALSE(LooksOffScale(LocalScalesOf(k0, k1)));
}

// Random second points lie far apart where their first points are neighbours: a huge ratio.
TEST(LocalScale, RandomMatchesLookOffScaleAndFewMatchesCannotTell) {
  std::vector<Point2f> k0, k1;
  Grid(1.0, 0, 100000, &k0, &k1);  // Nearly every point replaced by a random one.
  const LocalScaleStats s = LocalScalesOf(k0, k1);
  EXPECT_GT(s.median_log2_ratio, 2);
  EXPECT_TRUE(LooksOffScale(s));
  k0.resize(15), k1.resize(15);
  Grid(1.0, 0, 0, &k0, &k1);
  k0.resize(15), k1.resize(15);
  EXPECT_TRUE(LooksOffScale(LocalScalesOf(k0, k1)));
  EXPECT_THROW(LocalScalesOf(k0, {}), std::invalid_argument);
  const LocalScaleStats none = LocalScalesOf({}, {});
  EXPECT_EQ(none.num_matches, 0);
  EXPECT_TRUE(LooksOffScale(none));
}

}  // namespace
}  // namespace cgmatch
