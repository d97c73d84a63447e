#include "db_io/centroid_quantizer.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

QuantizerOptions Centroid() {
  QuantizerOptions options;  // cell 8, sub-bins of 4.
  options.rule = QuantizationRule::kCentroid;
  return options;
}

TEST(CentroidQuantizer, MatchesInOneCellShareOneKeypointAtTheBestSubBinsWeightedMean) {
  CentroidKeypointBinner cells(Centroid());
  // COLMAP cell [0, 8)^2 (hloc coordinates - 0.5). Sub-bin (0, 0) gets 1, sub-bin (1, 1) 3.
  cells.Add(0.5f, 0.5f, 1.0f);
  cells.Add(4.5f, 4.5f, 1.0f);
  cells.Add(6.5f, 5.5f, 2.0f);
  const auto kps = cells.Finalize();
  ASSERT_EQ(kps.size(), 1u);
  // COLMAP x = (5 + 2*7)/3, y = (5 + 2*6)/3; returned in hloc's convention.
  EXPECT_FLOAT_EQ(kps[0].x, 19.0f / 3 - 0.5f);
  EXPECT_FLOAT_EQ(kps[0].y, 17.0f / 3 - 0.5f);
  EXPECT_DOUBLE_EQ(kps[0].score, 4.0);
}

TEST(CentroidQuantizer, MaxKeypointsKeepsTheCellsOfHighestTotalScoreInRowMajorOrder) {
  QuantizerOptions options = Centroid();
  options.max_keypoints = 2;
  CentroidKeypointBinner cells(options);
  cells.Add(0.5f, 0.5f, 0.5f);
  cells.Add(16.5f, 0.5f, 3.0f);
  cells.Add(32.5f, 0.5f, 1.0f);
  cells.Add(33.5f, 1.5f, 1.0f);  // Cell col 4 totals 2.0.
  const auto kps = cells.Finalize();
  ASSERT_EQ(kps.size(), 2u);
  EXPECT_FLOAT_EQ(kps[0].x, 16.5f);
  EXPECT_FLOAT_EQ(kps[1].x, 33.0f);
}

TEST(CentroidQuantizer, GreedyOneToOneKeepsTheBestScoreFirst) {
  const auto out = GreedyUniqueMatches({0, 0, 1, 1, -1}, {0, 1, 1, 0, 2}, {0.9f, 0.8f, 0.7f, 0.95f, 1.0f});
  // 0.95 (1->0) first, then 0.9 (0->0) loses keypoint 0 of image1, 0.8 (0->1) is kept.
  ASSERT_EQ(out.matches.size(), 2u);
  EXPECT_EQ(out.matches[0], (FeatureMatch{0, 1}));
  EXPECT_EQ(out.matches[1], (FeatureMatch{1, 0}));
}

TEST(CentroidQuantizer, NeedsMaxErrorWithinTheCell) {
  QuantizerOptions options = Centroid();
  options.max_error = 16;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  options.rule = QuantizationRule::kHloc;  // hloc takes max(cell_size, max_error).
  EXPECT_NO_THROW(options.Check());
}

}  // namespace
}  // namespace cgmatch
