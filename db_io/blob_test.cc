#include "db_io/blob.h"

#include <gtest/gtest.h>

#include <cstring>

namespace cgmatch {
namespace {

TEST(PairId, MatchesColmapFormula) {
  EXPECT_EQ(ImagePairToPairId(1, 2), 2147483647ull * 1 + 2);
  EXPECT_EQ(ImagePairToPairId(2, 1), ImagePairToPairId(1, 2));
  EXPECT_EQ(ImagePairToPairId(7, 3), 2147483647ull * 3 + 7);
  EXPECT_TRUE(SwapImagePair(7, 3));
  EXPECT_FALSE(SwapImagePair(3, 7));
}

TEST(PairId, RoundTripsThroughLargeIds) {
  for (const auto& [a, b] : std::vector<std::pair<image_t, image_t>>{{1, 2}, {5, 100000}, {2147483645, 2147483646}}) {
    const auto [x, y] = PairIdToImagePair(ImagePairToPairId(b, a));
    EXPECT_EQ(x, a);
    EXPECT_EQ(y, b);
  }
}

TEST(Blob, KeypointsAreRowMajorFloat32) {
  const Blob blob = KeypointsToBlob({{1.5f, 2.5f}, {3.f, 4.f}});
  EXPECT_EQ(blob.rows, 2);
  EXPECT_EQ(blob.cols, 2);
  ASSERT_EQ(blob.data.size(), 16u);
  float raw[4];
  std::memcpy(raw, blob.data.data(), 16);
  EXPECT_EQ(raw[0], 1.5f);
  EXPECT_EQ(raw[1], 2.5f);
  EXPECT_EQ(raw[2], 3.f);
  EXPECT_EQ(raw[3], 4.f);
}

TEST(Blob, ReadsSixColumnSiftKeypoints) {
  Blob blob;
  blob.rows = 1;
  blob.cols = 6;
  const float row[6] = {10, 20, 1, 0, 0, 1};
  blob.data.resize(sizeof(row));
  std::memcpy(blob.data.data(), row, sizeof(row));
  const auto kps = KeypointsFromBlob(blob, "test");
  ASSERT_EQ(kps.size(), 1u);
  EXPECT_EQ(kps[0].x, 10);
  EXPECT_EQ(kps[0].y, 20);
}

TEST(Blob, RejectsInconsistentSizes) {
  Blob blob = KeypointsToBlob({{1, 2}});
  blob.rows = 2;
  EXPECT_THROW(KeypointsFromBlob(blob, "kp"), std::runtime_error);
  Blob three = MatchesToBlob({{1, 2}});
  three.cols = 3;
  EXPECT_THROW(MatchesFromBlob(three, "m"), std::runtime_error);
  EXPECT_THROW(DoublesFromBytes(std::vector<uint8_t>(7), "d"), std::runtime_error);
}

TEST(Blob, MatchesAreRowMajorUint32) {
  const Blob blob = MatchesToBlob({{1, 2}, {3, 4}});
  uint32_t raw[4];
  ASSERT_EQ(blob.data.size(), sizeof(raw));
  std::memcpy(raw, blob.data.data(), sizeof(raw));
  EXPECT_EQ(raw[0], 1u);
  EXPECT_EQ(raw[1], 2u);
  EXPECT_EQ(raw[2], 3u);
  EXPECT_EQ(raw[3], 4u);
  EXPECT_EQ(MatchesFromBlob(blob, "m"), (std::vector<FeatureMatch>{{1, 2}, {3, 4}}));
}

}  // namespace
}  // namespace cgmatch
