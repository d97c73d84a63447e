#include "localization/reference_model.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <fstream>
#include <sstream>

#include "db_io/query_list.h"
#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"

namespace cgmatch {
namespace {

using testing::TempDir;

TEST(ReferenceModel, ReadsTheSyntheticModelAndKeepsIds) {
  TempDir dir;
  SyntheticSceneOptions options;
  options.num_images = 4;
  WriteSyntheticScene(dir.path().string(), options);
  const auto model = ReadReferenceModel(dir.File("gt_model"));
  ASSERT_EQ(model.cameras.size(), 1u);
  EXPECT_EQ(model.cameras[0].model_id, 1);
  EXPECT_EQ(model.cameras[0].params, (std::vector<double>{600, 600, 320, 240}));
  ASSERT_EQ(model.images.size(), 4u);
  EXPECT_EQ(model.images[2].record.name, "view_02.png");
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddModelToDatabase(&db, model);
  EXPECT_EQ(db.FindImage("view_03.png")->image_id, 4u);
  EXPECT_THROW(AddModelToDatabase(&db, model), std::runtime_error);
}

TEST(ReferenceModel, MissingPartsAreReportedBeforeColmapSeesThem) {
  TempDir dir;
  EXPECT_THROW(ReadReferenceModel(dir.File("none")), std::runtime_error);
  std::filesystem::create_directories(dir.File("partial"));
  std::ofstream(dir.File("partial/cameras.txt")) << "";
  try {
    ReadReferenceModel(dir.File("partial"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no images.bin or images.txt"), std::string::npos);
  }
}

TEST(ReferenceModel, SplitModelHoldsOutQueriesWithIntrinsicsAndNearestFirstPairs) {
  TempDir dir;
  SyntheticSceneOptions options;
  options.num_images = 5;
  WriteSyntheticScene(dir.path().string(), options);
  SplitModel(dir.File("gt_model"), {"view_02.png"}, dir.File("split"));
  const auto reference = ReadReferenceModel(dir.File("split/reference"));
  ASSERT_EQ(reference.images.size(), 4u);
  EXPECT_EQ(reference.images[2].record.name, "view_03.png");
  EXPECT_EQ(reference.images[2].record.image_id, 4u);  // Ids are kept.
  const auto queries = ReadQueryList(dir.File("split/queries_with_intrinsics.txt"));
  ASSERT_EQ(queries.size(), 1u);
  EXPECT_EQ(queries[0].camera.params, (std::vector<double>{600, 600, 320, 240}));
  // Ring cameras 30 degrees apart: views 1 and 3 are nearest to view 2, then 0 and 4.
  const auto pairs = ReadPairsFile(dir.File("split/pairs_loc.txt"), {});
  ASSERT_EQ(pairs.size(), 4u);
  EXPECT_EQ(pairs[0].name0, "view_02.png");
  EXPECT_TRUE((pairs[0].name1 == "view_01.png" && pairs[1].name1 == "view_03.png") ||
              (pairs[0].name1 == "view_03.png" && pairs[1].name1 == "view_01.png"));
  EXPECT_THROW(SplitModel(dir.File("gt_model"), {"nope.png"}, dir.File("x")), std::invalid_argument);
}

// Parses images.txt/cameras.txt ourselves (an independent reading of the model) and
// checks that noise-free synthetic matches satisfy x1^T F x0 = 0.
TEST(SyntheticScene, NoiseFreeMatchesObeyTheEpipolarGeometry) {
  TempDir dir;
  WriteSyntheticScene(dir.path().string(), SyntheticSceneOptions{});
  SyntheticMatchOptions options;
  options.noise_px = 0;
  options.outlier_ratio = 0;
  options.num_points = 500;
  const auto blocks = SynthesizeMatches(dir.File("gt_model"), {{"view_00.png", "view_02.png"}}, options);
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_GT(blocks[0].matches.size(), 200u);

  std::map<std::string, std::pair<Eigen::Matrix3d, Eigen::Vector3d>> poses;
  std::ifstream images(dir.File("gt_model/images.txt"));
  std::string line;
  bool header = true;
  while (std::getline(images, line)) {
    if (!line.empty() && line[0] == '#') continue;
    if (header) {
      std::istringstream s(line);
      int id, cam;
      double qw, qx, qy, qz, tx, ty, tz;
      std::string name;
      s >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> cam >> name;
      poses[name] = {Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix(), Eigen::Vector3d(tx, ty, tz)};
    }
    header = !header;
  }
  Eigen::Matrix3d K;
  K << 600, 0, 320, 0, 600, 240, 0, 0, 1;
  const auto& [R0, t0] = poses.at("view_00.png");
  const auto& [R1, t1] = poses.at("view_02.png");
  const Eigen::Matrix3d R = R1 * R0.transpose();
  const Eigen::Vector3d t = t1 - R * t0;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d F = K.inverse().transpose() * tx * R * K.inverse();
  for (const auto& m : blocks[0].matches) {
    // Raw matches are in hloc's convention, the model in COLMAP's.
    const Eigen::Vector3d x0(m.x0 + 0.5, m.y0 + 0.5, 1), x1(m.x1 + 0.5, m.y1 + 0.5, 1);
    const Eigen::Vector3d line1 = F * x0;
    EXPECT_LT(std::abs(x1.dot(line1)) / line1.head<2>().norm(), 1e-3);  // Distance in pixels.
  }
}

}  // namespace
}  // namespace cgmatch
