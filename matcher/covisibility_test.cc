#include "matcher/covisibility.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace cgmatch {
namespace {

TEST(CovisibilityStats, OfTwoMapsAndTheirMutualNeighbours) {
  // Ten cells in all: 0.1, 0.2, ..., 1.0 split over a 2 x 2 and a 3 x 2 map.
  const ConfidenceMap w0{2, 2, {0.1f, 0.9f, 0.5f, 0.3f}};
  const ConfidenceMap w1{3, 2, {1.0f, 0.2f, 0.4f, 0.6f, 0.7f, 0.8f}};
  // Cells 1 and 2 of w0 are mutual neighbours of cells 0 and 5 of w1.
  const CovisibilityStats s = CovisibilityStatsOf(w0, w1, {-1, 0, 5, -1});
  EXPECT_NEAR(s.mean, 0.55, 1e-6);
  EXPECT_NEAR(s.q90, 0.9, 1e-6);            // Nearest rank: the 9th of 10.
  EXPECT_NEAR(s.spread, 0.28722813, 1e-6);  // Population standard deviation of 0.1..1.0.
  EXPECT_NEAR(s.mutual, 0.5, 1e-12);        // 2 of the smaller map's 4 cells.
  EXPECT_NEAR(s.mutual_weighted, (0.9 * 1.0 + 0.5 * 0.8) / 4, 1e-6);
  EXPECT_EQ(CovisibilityScore(s), s.mutual_weighted);
}

// The score is bounded and grows with the mutual neighbours and with their confidence.
TEST(CovisibilityStats, ScoreGrowsWithConfidentMutualNeighbours) {
  const ConfidenceMap low{10, 10, std::vector<float>(100, 0.4f)};
  ConfidenceMap high = low;
  for (size_t i = 0; i < 30; ++i) high.values[i] = 0.95f;
  std::vector<int64_t> none(100, -1), some = none, more = none;
  for (int64_t i = 0; i < 30; ++i) some[static_cast<size_t>(i)] = i;
  for (int64_t i = 0; i < 60; ++i) more[static_cast<size_t>(i)] = 99 - i;
  const auto score = [](const ConfidenceMap& a, const ConfidenceMap& b, const std::vector<int64_t>& m) {
    return CovisibilityScore(CovisibilityStatsOf(a, b, m));
  };
  EXPECT_EQ(score(high, high, none), 0.0);
  EXPECT_GT(score(high, high, some), score(low, low, some));
  EXPECT_GT(score(low, low, more), score(low, low, some));
  const ConfidenceMap ones{10, 10, std::vector<float>(100, 1.0f)};
  std::vector<int64_t> all(100);
  for (int64_t i = 0; i < 100; ++i) all[static_cast<size_t>(i)] = i;
  EXPECT_EQ(score(ones, ones, all), 1.0);
}

TEST(CovisibilityStats, RefusesWhatDoesNotFit) {
  const ConfidenceMap ok{1, 1, {0.5f}};
  EXPECT_THROW(CovisibilityStatsOf({2, 2, {0.1f}}, ok, {-1, -1, -1, -1}), std::invalid_argument);
  EXPECT_THROW(CovisibilityStatsOf(ok, {1, 2, {0.1f, 0.2f, 0.3f}}, {-1}), std::invalid_argument);
  EXPECT_THROW(CovisibilityStatsOf({}, ok, {}), std::invalid_argument);
  EXPECT_THROW(CovisibilityStatsOf(ok, ok, {-1, -1}), std::invalid_argument);  // One entry per cell of w0.
  EXPECT_THROW(CovisibilityStatsOf(ok, ok, {1}), std::invalid_argument);       // No cell 1 in w1.
}

}  // namespace
}  // namespace cgmatch
