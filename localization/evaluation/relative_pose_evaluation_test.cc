#include "localization/evaluation/relative_pose_evaluation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <set>

#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"

namespace cgmatch {
namespace {

using testing::TempDir;

// Projection written out independently of the evaluation code: x = K (R X + t), COLMAP
// pixel coordinates for a PINHOLE camera.
Eigen::Vector2d Project(const PosedImage& image, const Eigen::Vector3d& X) {
  const auto& p = image.camera.params;
  const Eigen::Quaterniond q(image.pose.qvec[0], image.pose.qvec[1], image.pose.qvec[2], image.pose.qvec[3]);
  const Eigen::Vector3d x = q * X + Eigen::Vector3d(image.pose.tvec[0], image.pose.tvec[1], image.pose.tvec[2]);
  return {p[0] * x.x() / x.z() + p[2], p[1] * x.y() / x.z() + p[3]};
}

std::vector<PointMatch> SceneMatches(const PosedImage& a, const PosedImage& b, size_t num_inliers,
                                     size_t num_outliers, double noise) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1), ux(0, 640), uy(0, 480);
  std::normal_distribution<double> n(0, noise);
  std::vector<PointMatch> matches;
  while (matches.size() < num_inliers) {
    const Eigen::Vector3d X(u(rng), u(rng), u(rng));
    const Eigen::Vector2d p = Project(a, X), q = Project(b, X);
    matches.push_back({p.x() + n(rng), p.y() + n(rng), q.x() + n(rng), q.y() + n(rng)});
  }
  for (size_t k = 0; k < num_outliers; ++k) matches.push_back({ux(rng), uy(rng), ux(rng), uy(rng)});
  return matches;
}

struct Ring {
  TempDir dir;
  std::vector<PosedImage> images;
  Ring() {
    WriteSyntheticScene(dir.path().string(), {});
    images = ReadPosedImages(dir.File("gt_model"));
  }
};

TEST(RelativePoseEvaluation, ExactMatchesGiveZeroErrorAndFullPrecision) {
  Ring ring;
  ASSERT_EQ(ring.images.size(), 8u);
  const auto r = EvaluateRelativePose(SceneMatches(ring.images[0], ring.images[1], 300, 0, 0), ring.images[0],
                                      ring.images[1], {});
  EXPECT_EQ(r.num_matches, 300u);
  EXPECT_EQ(r.precision, 1.0);
  EXPECT_LT(r.rotation_error_deg, 1e-3);
  EXPECT_LT(r.translation_error_deg, 1e-3);
  EXPECT_GE(r.num_inliers, 295u);
}

TEST(RelativePoseEvaluation, OutliersLowerPrecisionButNotThePose) {
  Ring ring;
  const auto r = EvaluateRelativePose(SceneMatches(ring.images[2], ring.images[3], 300, 100, 0.3), ring.images[2],
                                      ring.images[3], {});
  EXPECT_NEAR(r.precision, 0.75, 0.02);  // Random outliers rarely fall on their epipolar line.
  // OpenCV's RANSAC has no local optimisation: 0.3 px noise against a 0.5 px threshold
  // leaves a degree or so (measured 1.35).
  EXPECT_LT(r.PoseError(), 3.0);
  // Swapping the images swaps the roles; the errors stay small.
  std::vector<PointMatch> swapped;
  for (const auto& m : SceneMatches(ring.images[2], ring.images[3], 300, 0, 0)) swapped.push_back({m.x1, m.y1, m.x0, m.y0});
  EXPECT_LT(EvaluateRelativePose(swapped, ring.images[3], ring.images[2], {}).PoseError(), 1e-3);
}

TEST(RelativePoseEvaluation, RansacOrderSeedChangesOnlyWhichSamplesAreDrawn) {
  Ring ring;
  const auto matches = SceneMatches(ring.images[2], ring.images[3], 300, 100, 0.3);
  std::set<double> errors;
  for (unsigned seed : {0u, 1u, 2u, 3u, 4u}) {
    RelativePoseEvalOptions options;
    options.ransac_order_seed = seed;
    const auto r = EvaluateRelativePose(matches, ring.images[2], ring.images[3], options);
    EXPECT_EQ(r.num_matches, 400u);
    EXPECT_NEAR(r.precision, 0.75, 0.02);  // Per match: the order cannot change it.
    EXPECT_LT(r.PoseError(), 3.0) << seed;
    errors.insert(r.PoseError());
    // The same seed draws the same samples.
    EXPECT_EQ(EvaluateRelativePose(matches, ring.images[2], ring.images[3], options).PoseError(), r.PoseError());
  }
  EXPECT_GE(errors.size(), 3u);  // No refinement: each order's best minimal sample has its own error.
}

TEST(RelativePoseEvaluation, TooFewMatchesIsAnInfiniteError) {
  Ring ring;
  const auto r = EvaluateRelativePose(SceneMatches(ring.images[0], ring.images[1], 4, 0, 0), ring.images[0],
                                      ring.images[1], {});
  EXPECT_EQ(r.precision, 1.0);
  EXPECT_TRUE(std::isinf(r.PoseError()));
  EXPECT_TRUE(std::isinf(EvaluateRelativePose({}, ring.images[0], ring.images[1], {}).PoseError()));
}

TEST(RelativePoseEvaluation, OverlapIsTheAngleBetweenOpticalAxes) {
  Ring ring;
  // Cameras 30 degrees apart on a ring of radius 4 at height 1, all looking at the origin:
  // neighbours' axes are acos((16 cos 30deg + 1) / 17) = 29.08 degrees apart, the next ones
  // acos((16 cos 60deg + 1) / 17) = 58.03 degrees.
  EXPECT_NEAR(ViewingAngleDeg(ring.images[0].pose, ring.images[1].pose), 29.08, 0.01);
  EXPECT_NEAR(ViewingAngleDeg(ring.images[0].pose, ring.images[2].pose), 58.034, 0.001);
  EXPECT_EQ(OverlappingPairs(ring.images, 20).size(), 0u);
  EXPECT_EQ(OverlappingPairs(ring.images, 30).size(), 7u);
  EXPECT_EQ(OverlappingPairs(ring.images, 60).size(), 13u);
  EXPECT_EQ(OverlappingPairs(ring.images, 180).size(), 28u);
}

}  // namespace
}  // namespace cgmatch
