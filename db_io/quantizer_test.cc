// hloc's rule, by hand-worked cases; the bit-for-bit comparison with hloc's own code on real
// and adversarial inputs is plugin/python/hloc_quantization_test.py.
#include "db_io/quantizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <set>

#include "db_io/numpy_argsort.h"

namespace cgmatch {
namespace {

// The keypoints hloc's rule makes of (x, y, score) match ends given in order.
std::vector<ScoredKeypoint> Binned(const std::vector<std::array<float, 3>>& ends, int max_keypoints = 0,
                                   bool exact_positions = false) {
  QuantizerOptions options;  // cell 8, bins 4.
  options.max_keypoints = max_keypoints;
  HlocKeypointBinner binner(options, exact_positions);
  for (const auto& [x, y, score] : ends) binner.Add(x, y, score);
  return binner.Finalize();
}

TEST(HlocLattice, CellsAreCentredOnMultiplesOfTheSpacingAndBordersRoundHalfToEven) {
  // hloc x + 0.5 is the COLMAP coordinate; cells of 8 are centred on 0, 8, 16, ... there.
  EXPECT_EQ(HlocLatticeCoordinate(3.4f, 8), -0.5f);   // 3.9 / 8 = 0.4875 -> 0
  EXPECT_EQ(HlocLatticeCoordinate(3.5f, 8), -0.5f);   // 4 / 8 = 0.5 -> 0 (half to even)
  EXPECT_EQ(HlocLatticeCoordinate(3.6f, 8), 7.5f);    // 4.1 / 8 -> 1
  EXPECT_EQ(HlocLatticeCoordinate(11.5f, 8), 15.5f);  // 12 / 8 = 1.5 -> 2 (half to even)
  EXPECT_EQ(HlocLatticeCoordinate(19.5f, 8), 15.5f);  // 20 / 8 = 2.5 -> 2
  EXPECT_EQ(HlocLatticeCoordinate(2.25f, 0), 2.25f);  // Spacing 0: the position itself.
  EXPECT_EQ(HlocLatticeCoordinate(0.1f, 1), 0.5f);    // 0.6 -> 1
}

TEST(HlocBinner, TheKeypointIsTheBestBinsLatticePointAndItsScoreThatBinsSum) {
  // All in the cell centred on (7.5, 7.5) (COLMAP 8, 8): x + 0.5 in (4, 12). Bins (3.5, 3.5)
  // with 1, (7.5, 7.5) with 0.75 + 0.5.
  const auto kps = Binned({{5.0f, 5.0f, 1.0f}, {9.0f, 9.0f, 0.75f}, {8.0f, 7.0f, 0.5f}});
  ASSERT_EQ(kps.size(), 1u);
  EXPECT_EQ(kps[0].x, 7.5f);
  EXPECT_EQ(kps[0].y, 7.5f);
  EXPECT_EQ(kps[0].score, 1.25f);
}

TEST(HlocBinner, TiedBinsKeepTheFirstInserted) {
  const auto kps = Binned({{9.0f, 9.0f, 1.0f}, {5.0f, 5.0f, 1.0f}});  // Bin (7.5, 7.5) first, same sum.
  ASSERT_EQ(kps.size(), 1u);
  EXPECT_EQ(kps[0].x, 7.5f);
}

TEST(HlocBinner, NeighbouringCellsCanShareABinPointSoKeypointsCanRepeat) {
  // Bin lattice point 11.5 (COLMAP 12) lies on the border between cells 7.5 and 15.5:
  // 11.4 falls to cell 7.5 (11.9 / 8 -> 1), 11.6 to cell 15.5 (12.1 / 8 -> 2), both to bin 11.5.
  const auto kps = Binned({{11.4f, 7.5f, 1.0f}, {11.6f, 7.5f, 1.0f}});
  ASSERT_EQ(kps.size(), 2u);
  EXPECT_EQ(kps[0].x, 11.5f);
  EXPECT_EQ(kps[1].x, 11.5f);
}

TEST(HlocBinner, MaxKeypointsRanksByDescendingScoreAndCuts) {
  const auto kps = Binned({{0.0f, 0.0f, 0.5f}, {16.0f, 0.0f, 3.0f}, {32.0f, 0.0f, 1.0f}}, 2);
  ASSERT_EQ(kps.size(), 2u);
  EXPECT_EQ(kps[0].x, 15.5f);
  EXPECT_EQ(kps[1].x, 31.5f);
}

TEST(HlocBinner, ExactPositionsKeepEveryDistinctPointInFirstSeenOrder) {
  const auto kps = Binned({{3.25f, 1.0f, 0.5f}, {1.0f, 2.0f, 0.25f}, {3.25f, 1.0f, 0.5f}}, 8192, true);
  ASSERT_EQ(kps.size(), 2u);
  EXPECT_EQ(kps[0].x, 3.25f);
  EXPECT_EQ(kps[0].score, 1.0f);
  EXPECT_EQ(kps[1].y, 2.0f);
}

TEST(HlocAssigner, NearestWithinMaxErrorInclusive) {
  const HlocKeypointAssigner assigner({{10, 10, 1}, {13, 10, 1}, {30, 30, 1}}, 4.0);
  EXPECT_EQ(assigner.Assign(11, 10), 0);
  EXPECT_EQ(assigner.Assign(12.6f, 10), 1);
  EXPECT_EQ(assigner.Assign(30, 34), 2);
  EXPECT_EQ(assigner.Assign(30, 34.5f), -1);
  EXPECT_EQ(HlocKeypointAssigner({}, 4.0).Assign(1, 1), -1);
}

TEST(UniqueMatches, AMatchSurvivesOnlyIfItIsTheBestOfBothItsKeypoints) {
  // Keypoint 0 of image0 is matched to 0 (0.9) and 1 (0.5); keypoint 1 of image1 has a
  // better match from keypoint 2 (0.8); keypoint 1 of image0 is unassigned.
  const auto out = UniqueMatches({0, 0, 2, 1, -1}, {0, 1, 1, -1, 3}, {0.9f, 0.5f, 0.8f, 1.0f, 1.0f});
  ASSERT_EQ(out.matches.size(), 2u);
  EXPECT_EQ(out.matches[0], (FeatureMatch{0, 0}));
  EXPECT_EQ(out.matches[1], (FeatureMatch{2, 1}));
  EXPECT_EQ(out.scores[1], 0.8f);
  // A row that is best for its image0 keypoint but not for its image1 keypoint is dropped.
  const auto lost = UniqueMatches({0, 1}, {5, 5}, {0.9f, 0.95f});
  ASSERT_EQ(lost.matches.size(), 1u);
  EXPECT_EQ(lost.matches[0], (FeatureMatch{1, 5}));
  EXPECT_TRUE(UniqueMatches({}, {}, {}).matches.empty());
}

TEST(QuantizerOptions, AreChecked) {
  QuantizerOptions bad;
  bad.cell_size = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = QuantizerOptions{};
  bad.max_error = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = QuantizerOptions{};
  bad.max_keypoints = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  EXPECT_EQ(FindQuantizerPreset("loftr_aachen").max_error, 2);
  EXPECT_THROW(FindQuantizerPreset("sift"), std::invalid_argument);
}

TEST(NumpyArgsortProperty, IsASortingPermutationForAnyInput) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const size_t n = std::uniform_int_distribution<size_t>(0, trial < 150 ? 40 : 3000)(rng);
    std::vector<int64_t> values(n);
    const int64_t range = std::uniform_int_distribution<int64_t>(1, 50)(rng);
    for (auto& v : values) v = std::uniform_int_distribution<int64_t>(0, range)(rng);
    if (trial % 7 == 0) std::sort(values.begin(), values.end());
    if (trial % 11 == 0) std::reverse(values.begin(), values.end());
    const auto order = NumpyArgsort(values);
    ASSERT_EQ(order.size(), n);
    std::vector<int64_t> seen(order);
    std::sort(seen.begin(), seen.end());
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(seen[i], static_cast<int64_t>(i));
    for (size_t i = 1; i < n; ++i) ASSERT_LE(values[order[i - 1]], values[order[i]]);
  }
}

TEST(ScipyKdTreeProperty, FindsAPointAtTheSmallestDistance) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    const size_t n = std::uniform_int_distribution<size_t>(1, 400)(rng);
    std::vector<std::array<double, 2>> points(n);
    const int grid = std::uniform_int_distribution<int>(2, 30)(rng);  // Many duplicates and ties.
    for (auto& p : points) {
      p = {double(std::uniform_int_distribution<int>(0, grid)(rng)), double(std::uniform_int_distribution<int>(0, grid)(rng))};
    }
    const ScipyKdTree tree(points);
    for (int q = 0; q < 20; ++q) {
      const std::array<double, 2> x{std::uniform_real_distribution<double>(-2, grid + 2)(rng),
                                    std::uniform_int_distribution<int>(0, 2 * grid)(rng) * 0.5};
      double best = INFINITY;
      for (const auto& p : points) best = std::min(best, (p[0] - x[0]) * (p[0] - x[0]) + (p[1] - x[1]) * (p[1] - x[1]));
      const auto found = tree.Nearest(x);
      ASSERT_GE(found.index, 0);
      const auto& p = points[found.index];
      ASSERT_EQ((p[0] - x[0]) * (p[0] - x[0]) + (p[1] - x[1]) * (p[1] - x[1]), best);
      ASSERT_EQ(found.distance, std::sqrt(best));
    }
  }
}

}  // namespace
}  // namespace cgmatch
