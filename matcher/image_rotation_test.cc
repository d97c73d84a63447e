#include "matcher/image_rotation.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace cgmatch {
namespace {

// Every pixel holds its own index, so a rotated pixel tells where it came from.
GrayImage IndexImage(int width, int height) {
  GrayImage image{width, height, std::vector<uint8_t>(static_cast<size_t>(width) * height)};
  for (size_t i = 0; i < image.pixels.size(); ++i) image.pixels[i] = static_cast<uint8_t>(i);
  return image;
}

TEST(ImageRotation, QuarterTurnsOfNormalisesAndRefuses) {
  EXPECT_EQ(QuarterTurnsOf(0), 0);
  EXPECT_EQ(QuarterTurnsOf(90), 1);
  EXPECT_EQ(QuarterTurnsOf(180), 2);
  EXPECT_EQ(QuarterTurnsOf(-90), 3);
  EXPECT_EQ(QuarterTurnsOf(450), 1);
  EXPECT_THROW(QuarterTurnsOf(45), std::invalid_argument);
}

TEST(ImageRotation, ClockwiseQuarterTurnOfASmallImage) {
  // 3 x 2 image    rows: [0 1 2] [3 4 5]  ->  clockwise: 2 x 3, rows [3 0] [4 1] [5 2].
  const GrayImage r = RotateClockwise(IndexImage(3, 2), 1);
  ASSERT_EQ(r.width, 2);
  ASSERT_EQ(r.height, 3);
  EXPECT_EQ(r.pixels, (std::vector<uint8_t>{3, 0, 4, 1, 5, 2}));
  EXPECT_EQ(RotateClockwise(IndexImage(3, 2), 2).pixels, (std::vector<uint8_t>{5, 4, 3, 2, 1, 0}));
  EXPECT_EQ(RotateClockwise(IndexImage(3, 2), 3).pixels, (std::vector<uint8_t>{2, 5, 1, 4, 0, 3}));
}

TEST(ImageRotation, FourQuarterTurnsAreTheIdentity) {
  const GrayImage image = IndexImage(7, 5);
  GrayImage r = image;
  for (int i = 0; i < 4; ++i) r = RotateClockwise(r, 1);
  EXPECT_EQ(r.width, image.width);
  EXPECT_EQ(r.pixels, image.pixels);
  EXPECT_EQ(RotateClockwise(RotateClockwise(image, 1), 3).pixels, image.pixels);
}

// Property: the centre of every rotated pixel maps back to the centre of the original pixel
// whose value it holds, for every turn and both aspect ratios.
TEST(ImageRotation, UnrotatePointInvertsThePixelMap) {
  for (auto [w, h] : {std::pair{7, 5}, std::pair{4, 9}}) {
    const GrayImage image = IndexImage(w, h);
    for (int q = 0; q < 4; ++q) {
      const GrayImage r = RotateClockwise(image, q);
      for (int y = 0; y < r.height; ++y) {
        for (int x = 0; x < r.width; ++x) {
          const Point2f p = UnrotatePoint({x + 0.5f, y + 0.5f}, q, w, h);
          const int c = static_cast<int>(p.x), row = static_cast<int>(p.y);
          ASSERT_FLOAT_EQ(p.x, c + 0.5f) << "turns " << q;
          ASSERT_FLOAT_EQ(p.y, row + 0.5f) << "turns " << q;
          ASSERT_EQ(r.pixels[static_cast<size_t>(y) * r.width + x], image.pixels[static_cast<size_t>(row) * w + c])
              << "turns " << q << " at (" << x << ", " << y << ")";
        }
      }
    }
  }
}

TEST(ImageRotation, ImageCornersMapToCorners) {
  // The corner (0, 0) of a half-turned 8 x 6 image is the original's (8, 6).
  const Point2f p = UnrotatePoint({0, 0}, 2, 8, 6);
  EXPECT_FLOAT_EQ(p.x, 8);
  EXPECT_FLOAT_EQ(p.y, 6);
  const Point2f q = UnrotatePoint({0, 0}, 1, 8, 6);  // Top-left of the turned image: bottom-left.
  EXPECT_FLOAT_EQ(q.x, 0);
  EXPECT_FLOAT_EQ(q.y, 6);
}

TEST(ImageRotation, ConfidenceMapsTurnLikeImages) {
  ConfidenceMap map{3, 2, {0, 1, 2, 3, 4, 5}};
  const ConfidenceMap r = RotateClockwise(map, 1);
  EXPECT_EQ(r.width, 2);
  EXPECT_EQ(r.height, 3);
  EXPECT_EQ(r.values, (std::vector<float>{3, 0, 4, 1, 5, 2}));
}

}  // namespace
}  // namespace cgmatch
