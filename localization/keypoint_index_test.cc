#include "localization/keypoint_index.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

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

}  // namespace
}  // namespace cgmatch
