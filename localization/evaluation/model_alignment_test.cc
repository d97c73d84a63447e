#include "localization/evaluation/model_alignment.h"

#include <gtest/gtest.h>

#include <base/reconstruction.h>
#include <base/similarity_transform.h>

#include <Eigen/Geometry>

#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"

namespace cgmatch {
namespace {

using testing::TempDir;

TEST(ModelAlignment, ASimilarityTransformedModelAlignsBackExactly) {
  TempDir dir;
  WriteSyntheticScene(dir.path().string(), {});
  colmap::Reconstruction model;
  model.Read(dir.File("gt_model"));
  // What SfM gives: the same cameras in an arbitrary frame and scale; one image lost.
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  model.Transform(colmap::SimilarityTransform3(0.37, Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()), {5, -2, 9}));
  model.DeRegisterImage(3);
  std::filesystem::create_directories(dir.File("exact"));
  model.Write(dir.File("exact"));
  const ModelAlignment exact = AlignModelToGroundTruth(dir.File("exact"), dir.File("gt_model"));
  EXPECT_LT(exact.max_position, 1e-9);
  EXPECT_LT(exact.max_rotation_deg, 1e-6);
  // And one camera displaced by 0.1 (ground-truth units) along its viewing direction.
  auto& moved = model.Image(5);
  moved.SetTvec(moved.Tvec() + Eigen::Vector3d(0, 0, 0.1 * 0.37));
  std::filesystem::create_directories(dir.File("sfm"));
  model.Write(dir.File("sfm"));

  const ModelAlignment a = AlignModelToGroundTruth(dir.File("sfm"), dir.File("gt_model"));
  EXPECT_EQ(a.num_ground_truth, 8u);
  EXPECT_EQ(a.num_common, 7u);
  EXPECT_NEAR(a.scale, 1 / 0.37, 0.01);
  // The displaced camera pulls the least-squares similarity a little (about 0.1 degrees,
  // 0.01 in position, for 0.1 on one of 7 cameras 4 units from the centre).
  for (const auto& image : a.images) {
    EXPECT_LT(image.rotation_deg, 0.3) << image.name;
    if (image.name != "view_04.png") {
      EXPECT_LT(image.position, 0.03) << image.name;
    }
  }
  EXPECT_NEAR(a.max_position, 0.1, 0.03);  // The displaced camera (spread a little by the fit).
  EXPECT_LT(a.median_position, 0.03);
  EXPECT_THROW(AlignModelToGroundTruth(dir.File("nothing"), dir.File("gt_model")), std::runtime_error);
}

}  // namespace
}  // namespace cgmatch
