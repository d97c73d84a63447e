#include "db_io/quantizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

namespace cgmatch {
namespace {

TEST(Quantizer, MatchesInOneCellShareOneKeypointAtTheBestSubBin) {
  QuantizerOptions options;  // cell 8, sub-bins of 4.
  CellAccumulator cells(options);
  // Cell (0, 0) = [0, 8)^2. Sub-bin (0, 0) gets score 1, sub-bin (1, 1) gets 3 in total.
  cells.Add(1.0f, 1.0f, 1.0f);
  cells.Add(5.0f, 5.0f, 1.0f);
  cells.Add(7.0f, 6.0f, 2.0f);
  const auto kps = cells.Finalize();
  ASSERT_EQ(kps.size(), 1u);
  // Score-weighted mean of the best sub-bin: x = (5 + 2*7)/3, y = (5 + 2*6)/3.
  EXPECT_FLOAT_EQ(kps[0].point.x, 19.0f / 3);
  EXPECT_FLOAT_EQ(kps[0].point.y, 17.0f / 3);
  EXPECT_FLOAT_EQ(kps[0].score, 4.0f);
}

TEST(Quantizer, KeypointsAreOrderedRowMajorByCell) {
  CellAccumulator cells(QuantizerOptions{});
  cells.Add(20, 1, 1);   // row 0, col 2
  cells.Add(1, 9, 1);    // row 1, col 0
  cells.Add(9, 1, 1);    // row 0, col 1
  const auto kps = cells.Finalize();
  ASSERT_EQ(kps.size(), 3u);
  EXPECT_EQ(kps[0].point.x, 9);
  EXPECT_EQ(kps[1].point.x, 20);
  EXPECT_EQ(kps[2].point.y, 9);
}

TEST(Quantizer, MaxKeypointsKeepsTheBestCells) {
  QuantizerOptions options;
  options.max_keypoints = 2;
  CellAccumulator cells(options);
  cells.Add(1, 1, 0.5f);
  cells.Add(17, 1, 3.0f);
  cells.Add(33, 1, 1.0f);
  cells.Add(34, 2, 1.0f);  // Cell col 4 totals 2.0.
  const auto kps = cells.Finalize();
  ASSERT_EQ(kps.size(), 2u);
  EXPECT_EQ(kps[0].point.x, 17);
  EXPECT_FLOAT_EQ(kps[1].point.x, 33.5f);
}

TEST(Quantizer, OptionsAreChecked) {
  QuantizerOptions bad;
  bad.max_error = 16;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = QuantizerOptions{};
  bad.cell_size = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = QuantizerOptions{};
  bad.max_keypoints = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

TEST(KeypointIndex, FindsTheNearestWithinTheRadiusOnly) {
  const std::vector<Keypoint> kps = {{10, 10}, {13, 10}, {30, 30}};
  const KeypointIndex index(kps, 4.0);
  EXPECT_EQ(index.Nearest(11, 10), 0);
  EXPECT_EQ(index.Nearest(12.6f, 10), 1);
  EXPECT_EQ(index.Nearest(11.5f, 10), 0);  // Tie: lower index.
  EXPECT_EQ(index.Nearest(30, 34), 2);     // Exactly at the radius.
  EXPECT_EQ(index.Nearest(30, 34.5f), -1);
  EXPECT_EQ(index.Nearest(100, 100), -1);
}

TEST(AssignMatches, RemovesManyToOneKeepingTheBestScore) {
  const std::vector<Keypoint> k0 = {{4, 4}, {20, 4}};
  const std::vector<Keypoint> k1 = {{4, 4}, {20, 4}};
  const KeypointIndex i0(k0, 4), i1(k1, 4);
  const std::vector<RawMatch> raw = {
      {4, 4, 4, 4, 0.5f},    // k0=0 -> k1=0
      {5, 4, 20, 4, 0.9f},   // k0=0 -> k1=1 (better, wins k0=0)
      {20, 4, 21, 4, 0.7f},  // k0=1 -> k1=1 (k1=1 taken)
      {20, 5, 4, 5, 0.6f},   // k0=1 -> k1=0
      {50, 50, 4, 4, 1.0f},  // no keypoint near (50, 50)
  };
  const auto out = AssignMatches(raw, i0, i1);
  ASSERT_EQ(out.matches.size(), 2u);
  EXPECT_EQ(out.matches[0], (FeatureMatch{0, 1}));
  EXPECT_EQ(out.matches[1], (FeatureMatch{1, 0}));
  EXPECT_FLOAT_EQ(out.scores[0], 0.9f);
  EXPECT_FLOAT_EQ(out.scores[1], 0.6f);
}

TEST(DistinctPoints, KeepsExactCoordinates) {
  const auto kps = DistinctPoints({{{3.25f, 1}, 0.1f}, {{3.25f, 1}, 0.7f}, {{1, 2}, 0.2f}});
  ASSERT_EQ(kps.size(), 2u);
  EXPECT_EQ(kps[0].point.x, 3.25f);
  EXPECT_FLOAT_EQ(kps[0].score, 0.7f);
  EXPECT_EQ(kps[1].point.y, 2);
}

// Property tests on random matches.
std::vector<RawMatch> RandomMatches(std::mt19937& rng, int n, float w, float h) {
  std::uniform_real_distribution<float> ux(0, w), uy(0, h), us(0.01f, 1);
  std::vector<RawMatch> m(static_cast<size_t>(n));
  for (auto& r : m) r = {ux(rng), uy(rng), ux(rng), uy(rng), us(rng)};
  return m;
}

TEST(QuantizerProperty, EveryKeypointLiesInsideItsCell) {
  std::mt19937 rng(1);
  for (double cell : {8.0, 5.0, 16.0}) {
    QuantizerOptions options;
    options.cell_size = cell;
    options.max_error = std::min(4.0, cell);
    CellAccumulator cells(options);
    std::vector<RawMatch> matches = RandomMatches(rng, 5000, 200, 150);
    std::set<std::pair<int64_t, int64_t>> occupied;
    for (const auto& m : matches) {
      cells.Add(m.x0, m.y0, m.score);
      occupied.insert({static_cast<int64_t>(std::floor(m.y0 / cell)), static_cast<int64_t>(std::floor(m.x0 / cell))});
    }
    const auto kps = cells.Finalize();
    EXPECT_EQ(kps.size(), occupied.size());
    std::set<std::pair<int64_t, int64_t>> seen;
    for (const auto& k : kps) {
      const auto key = std::make_pair(static_cast<int64_t>(std::floor(k.point.y / cell)),
                                      static_cast<int64_t>(std::floor(k.point.x / cell)));
      EXPECT_TRUE(occupied.count(key)) << k.point.x << "," << k.point.y;
      EXPECT_TRUE(seen.insert(key).second) << "two keypoints in one cell";
    }
  }
}

TEST(QuantizerProperty, NoKeypointIsMatchedTwiceWithinAPair) {
  std::mt19937 rng(2);
  QuantizerOptions options;
  options.max_keypoints = 300;
  CellAccumulator c0(options), c1(options);
  const auto matches = RandomMatches(rng, 4000, 160, 120);
  for (const auto& m : matches) {
    c0.Add(m.x0, m.y0, m.score);
    c1.Add(m.x1, m.y1, m.score);
  }
  std::vector<Keypoint> k0, k1;
  for (const auto& k : c0.Finalize()) k0.push_back(k.point);
  for (const auto& k : c1.Finalize()) k1.push_back(k.point);
  EXPECT_EQ(k0.size(), 300u);
  const auto out = AssignMatches(matches, KeypointIndex(k0, 4), KeypointIndex(k1, 4));
  EXPECT_GT(out.matches.size(), 50u);
  std::set<uint32_t> used0, used1;
  for (const auto& m : out.matches) {
    EXPECT_TRUE(used0.insert(m.idx1).second);
    EXPECT_TRUE(used1.insert(m.idx2).second);
    EXPECT_LT(m.idx1, k0.size());
    EXPECT_LT(m.idx2, k1.size());
  }
}

TEST(QuantizerProperty, AssignedKeypointsAreWithinMaxErrorOfTheirMatch) {
  std::mt19937 rng(3);
  CellAccumulator c0(QuantizerOptions{}), c1(QuantizerOptions{});
  const auto matches = RandomMatches(rng, 3000, 100, 100);
  for (const auto& m : matches) {
    c0.Add(m.x0, m.y0, m.score);
    c1.Add(m.x1, m.y1, m.score);
  }
  std::vector<Keypoint> k0, k1;
  for (const auto& k : c0.Finalize()) k0.push_back(k.point);
  for (const auto& k : c1.Finalize()) k1.push_back(k.point);
  const KeypointIndex i0(k0, 4), i1(k1, 4);
  size_t assigned = 0;
  for (const auto& m : matches) {
    const auto a = i0.Nearest(m.x0, m.y0);
    if (a < 0) continue;
    ++assigned;
    EXPECT_LE(std::hypot(k0[a].x - m.x0, k0[a].y - m.y0), 4.0 + 1e-4);
  }
  EXPECT_GT(assigned, matches.size() / 2);
}

}  // namespace
}  // namespace cgmatch
