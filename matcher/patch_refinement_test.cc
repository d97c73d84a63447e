#include "matcher/patch_refinement.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace cgmatch {
namespace {

// A smooth, non-periodic texture (incommensurate wavelengths of 9–31 px).
double Texture(double x, double y) {
  return 0.5 + 0.15 * std::sin(0.31 * x + 0.7) * std::cos(0.23 * y) + 0.12 * std::sin(0.17 * x + 0.29 * y) +
         0.1 * std::cos(0.41 * y - 0.13 * x + 1.1) + 0.08 * std::sin(0.021 * x * y / 7.0 + 0.2 * x);
}

// The second image sees the first through p1 = A·p0 + t, with gain and bias: pixel (c, r) of
// image1 holds gain·Texture(A⁻¹((c, r) − t)) + bias, sampled exactly (no interpolation).
struct Warp {
  double a00, a01, a10, a11, tx, ty, gain, bias;
  Point2f Apply(Point2f p) const {
    return {static_cast<float>(a00 * p.x + a01 * p.y + tx), static_cast<float>(a10 * p.x + a11 * p.y + ty)};
  }
  FloatImage Render(int w, int h) const {
    const double det = a00 * a11 - a01 * a10;
    FloatImage image{w, h, std::vector<float>(static_cast<size_t>(w) * h)};
    for (int r = 0; r < h; ++r) {
      for (int c = 0; c < w; ++c) {
        const double u = c - tx, v = r - ty;
        const double x = (a11 * u - a01 * v) / det, y = (-a10 * u + a00 * v) / det;
        image.pixels[static_cast<size_t>(r) * w + c] = static_cast<float>(gain * Texture(x, y) + bias);
      }
    }
    return image;
  }
};

Warp Rotation(double degrees, double scale, double tx, double ty, double gain, double bias) {
  const double t = degrees * M_PI / 180;
  return {scale * std::cos(t), -scale * std::sin(t), scale * std::sin(t), scale * std::cos(t), tx, ty, gain, bias};
}

double Distance(Point2f a, Point2f b) { return std::hypot(a.x - b.x, a.y - b.y); }

// Matches on an 8-px grid of image0 (as the network gives them), their second points off the
// truth by up to `noise` px per axis.
void GridMatches(const Warp& warp, int w, int h, double noise, std::vector<Point2f>* p0, std::vector<Point2f>* p1,
                 std::vector<Point2f>* truth) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> off(-noise, noise);
  for (int y = 16; y < h - 16; y += 8) {
    for (int x = 16; x < w - 16; x += 8) {
      const Point2f a{static_cast<float>(x), static_cast<float>(y)};
      const Point2f t = warp.Apply(a);
      if (t.x < 16 || t.y < 16 || t.x > w - 17 || t.y > h - 17) continue;
      p0->push_back(a);
      truth->push_back(t);
      p1->push_back({static_cast<float>(t.x + off(rng)), static_cast<float>(t.y + off(rng))});
    }
  }
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(PatchRefinement, RecoversSubpixelPositionsUnderAffineMotionAndLighting) {
  const int w = 240, h = 200;
  const Warp identity{1, 0, 0, 1, 0, 0, 1, 0};
  const FloatImage image0 = identity.Render(w, h);
  for (const Warp& warp : {Warp{1, 0, 0, 1, 3.25, 1.75, 1, 0}, Rotation(15, 1.0, 20, -25, 1.3, -0.1),
                           Rotation(10, 0.8, 30, 20, 0.8, 0.05)}) {
    const FloatImage image1 = warp.Render(w, h);
    std::vector<Point2f> p0, p1, truth;
    GridMatches(warp, w, h, 0.7, &p0, &p1, &truth);
    ASSERT_GT(p0.size(), 200u);
    std::vector<double> before, after;
    for (size_t i = 0; i < p0.size(); ++i) before.push_back(Distance(p1[i], truth[i]));
    const PatchRefinementStats stats = RefineMatchesOnPatches(image0, image1, p0, &p1);
    for (size_t i = 0; i < p0.size(); ++i) after.push_back(Distance(p1[i], truth[i]));
    std::printf("warp a00 %.3f tx %.2f: refined %zu kept %zu, median error %.3f -> %.3f px, max %.3f\n", warp.a00,
                warp.tx, stats.refined, stats.kept, Median(before), Median(after),
                *std::max_element(after.begin(), after.end()));
    EXPECT_EQ(stats.refined + stats.kept, p0.size());
    EXPECT_GT(stats.refined, p0.size() * 9 / 10);
    EXPECT_GT(Median(before), 0.3);
    EXPECT_LT(Median(after), 0.03);
  }
}

TEST(PatchRefinement, OutliersAmongTheNeighboursDoNotSpoilTheAffineMotion) {
  const int w = 240, h = 200;
  const Warp warp = Rotation(12, 0.9, 25, 10, 1, 0);
  const FloatImage image0 = Warp{1, 0, 0, 1, 0, 0, 1, 0}.Render(w, h), image1 = warp.Render(w, h);
  std::vector<Point2f> p0, p1, truth;
  GridMatches(warp, w, h, 0.5, &p0, &p1, &truth);
  // Every seventh match is a gross outlier.
  std::vector<bool> outlier(p0.size(), false);
  for (size_t i = 0; i < p0.size(); i += 7) {
    p1[i].x += 30;
    outlier[i] = true;
  }
  const std::vector<Point2f> given = p1;
  RefineMatchesOnPatches(image0, image1, p0, &p1);
  std::vector<double> errors;
  size_t outliers_moved_far = 0;
  for (size_t i = 0; i < p0.size(); ++i) {
    if (outlier[i]) {
      outliers_moved_far += Distance(p1[i], given[i]) > 1.0;
      continue;
    }
    errors.push_back(Distance(p1[i], truth[i]));
  }
  EXPECT_LT(Median(errors), 0.03);
  EXPECT_EQ(outliers_moved_far, 0u);  // A move is bounded by max_shift.
}

TEST(PatchRefinement, LeavesPointsWithoutTextureOrNearTheBorderWhereTheyWere) {
  const int w = 120, h = 100;
  const FloatImage flat{w, h, std::vector<float>(static_cast<size_t>(w) * h, 0.4f)};
  std::vector<Point2f> p0, p1;
  for (int y = 10; y < 90; y += 8) {
    for (int x = 10; x < 110; x += 8) {
      p0.push_back({static_cast<float>(x), static_cast<float>(y)});
      p1.push_back({x + 0.3f, y - 0.2f});
    }
  }
  const std::vector<Point2f> given = p1;
  PatchRefinementStats stats = RefineMatchesOnPatches(flat, flat, p0, &p1);
  EXPECT_EQ(stats.refined, 0u);
  for (size_t i = 0; i < p1.size(); ++i) EXPECT_EQ(Distance(p1[i], given[i]), 0.0);

  const FloatImage textured = Warp{1, 0, 0, 1, 0, 0, 1, 0}.Render(w, h);
  std::vector<Point2f> edge0{{2, 50}, {60, 1}, {117.5f, 40}}, edge1 = edge0;
  stats = RefineMatchesOnPatches(textured, textured, edge0, &edge1);
  EXPECT_EQ(stats.refined, 0u);
}

TEST(PatchRefinement, RefusesMismatchedInputAndBadOptions) {
  const FloatImage image{8, 8, std::vector<float>(64, 0.f)};
  std::vector<Point2f> p0(3), p1(2);
  EXPECT_THROW(RefineMatchesOnPatches(image, image, p0, &p1), std::invalid_argument);
  EXPECT_THROW(RefineMatchesOnPatches(image, image, p0, nullptr), std::invalid_argument);
  const FloatImage broken{8, 8, std::vector<float>(10, 0.f)};
  p1.resize(3);
  EXPECT_THROW(RefineMatchesOnPatches(broken, image, p0, &p1), std::invalid_argument);
  PatchRefinementOptions options;
  options.patch_radius = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = {};
  options.min_neighbours = 2;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = {};
  options.max_shift = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options = {};
  options.min_correlation = 1.5;
  EXPECT_THROW(options.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
