#include "localization/evaluation/localization_evaluation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

namespace cgmatch {
namespace {

// A pose from a camera centre and a rotation about the y axis (independent of the
// evaluation code's conventions: t = -R C).
CameraPose PoseFrom(const Eigen::Vector3d& centre, double yaw_deg) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()));
  const Eigen::Vector3d t = -(q * centre);
  CameraPose pose;
  pose.qvec = {q.w(), q.x(), q.y(), q.z()};
  pose.tvec = {t.x(), t.y(), t.z()};
  return pose;
}

TEST(LocalizationEvaluation, ErrorsAreCentreDistanceAndGeodesicAngle) {
  const CameraPose gt = PoseFrom({1, 2, 3}, 30);
  const PoseError same = ComparePoses(gt, gt);
  EXPECT_NEAR(same.position, 0, 1e-12);
  EXPECT_NEAR(same.rotation_deg, 0, 1e-9);
  const PoseError e = ComparePoses(PoseFrom({1.3, 2, 3.4}, 33.5), gt);
  EXPECT_NEAR(e.position, 0.5, 1e-12);
  EXPECT_NEAR(e.rotation_deg, 3.5, 1e-9);
  // q and -q are the same rotation.
  CameraPose flipped = gt;
  for (double& q : flipped.qvec) q = -q;
  EXPECT_NEAR(ComparePoses(flipped, gt).rotation_deg, 0, 1e-9);
  EXPECT_NEAR(ComparePoses(PoseFrom({0, 0, 0}, 179), PoseFrom({0, 0, 0}, -179)).rotation_deg, 2, 1e-9);
}

TEST(LocalizationEvaluation, RecallPerThresholdAndSubsetWithMissingQueriesAsFailures) {
  std::map<std::string, CameraPose> gt, est;
  for (const char* name : {"a", "b", "c", "d"}) gt[name] = PoseFrom({0, 0, 0}, 0);
  est["a"] = PoseFrom({0.1, 0, 0}, 1);   // Within all three bins.
  est["b"] = PoseFrom({0.4, 0, 0}, 1);   // Within (0.5, 5) and (5, 10).
  est["c"] = PoseFrom({0.1, 0, 0}, 20);  // Too much rotation for every bin.
  const auto results = EvaluateLocalization(est, gt, {{"all", {"a", "b", "c", "d"}}, {"day", {"a", "b"}}}, {});
  ASSERT_EQ(results.size(), 2u);
  EXPECT_EQ(results[0].num_missing, 1u);
  EXPECT_EQ(results[0].recall, (std::vector<double>{0.25, 0.5, 0.5}));
  EXPECT_NEAR(results[0].median_position, 0.25, 1e-12);  // Of 0.1, 0.1, 0.4, inf.
  EXPECT_NEAR(results[0].median_rotation_deg, 10.5, 1e-9);   // Of 1, 1, 20, inf.
  EXPECT_EQ(results[1].recall, (std::vector<double>{0.5, 1, 1}));
  EXPECT_THROW(EvaluateLocalization(est, gt, {{"x", {"e"}}}, {}), std::invalid_argument);
}

TEST(LocalizationEvaluation, ThresholdsParse) {
  const auto t = ParsePoseThresholds("0.25,2;0.5,5;5,10");
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[1].position, 0.5);
  EXPECT_EQ(t[2].rotation_deg, 10);
  EXPECT_THROW(ParsePoseThresholds("0.25;2"), std::invalid_argument);
  EXPECT_THROW(ParsePoseThresholds("0.25,2x"), std::invalid_argument);
  LocalizationEvaluationOptions bad;
  bad.thresholds = {{0, 1}};
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
