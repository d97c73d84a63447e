// cgmatch verify / triangulate / map (the linked COLMAP library) against Debian's colmap
// binary on the same temple database.
#include <gtest/gtest.h>

#include <filesystem>

#include "db_io/colmap_database.h"
#include "localization/reference_model.h"
#include "localization/sfm.h"
#include "tests/temple_database.h"

#include <util/random.h>

namespace cgmatch {
namespace {

using testing::Cgmatch;
using testing::ModelStat;
using testing::RunCommand;
using testing::TempleDatabase;

TEST(SfmCommands, RansacVerificationAgreesWithColmapsMatchesImporter) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP();
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  const std::string theirs = t.dir.File("colmap.db");
  std::filesystem::copy_file(t.db, theirs);
  auto r = RunCommand(Cgmatch("verify --database_path " + t.db));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand("colmap matches_importer --database_path " + theirs + " --match_list_path " + t.pairs +
                 " --match_type pairs --SiftMatching.use_gpu 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ColmapDatabase a(t.db, ColmapDatabase::Mode::kOpenExisting), b(theirs, ColmapDatabase::Mode::kOpenExisting);
  EXPECT_EQ(a.NumVerifiedPairs(), b.NumVerifiedPairs());
  size_t ours = 0, colmap = 0;
  for (const auto& [id1, id2] : a.ReadMatchedPairs()) {
    ours += a.ReadTwoViewGeometry(id1, id2)->inlier_matches.size();
    colmap += b.ReadTwoViewGeometry(id1, id2)->inlier_matches.size();
  }
  std::printf("RANSAC inliers: cgmatch verify %zu, colmap matches_importer %zu\n", ours, colmap);
  EXPECT_NEAR(static_cast<double>(ours), static_cast<double>(colmap), 0.02 * colmap);
}

// Each pair's RANSAC starts from the same seed: whatever drew from COLMAP's generator before
// (the refinement's epipolar RANSAC in `reconstruct`, another process's history) the
// verified geometries are the same, so a resumed run gives the uninterrupted run's database.
TEST(SfmCommands, VerificationDependsOnThePairsMatchesAlone) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  const std::string second = t.dir.File("second.db");
  std::filesystem::copy_file(t.db, second);
  ColmapDatabase a(t.db, ColmapDatabase::Mode::kOpenExisting), b(second, ColmapDatabase::Mode::kOpenExisting);
  colmap::SetPRNGSeed(7);
  const VerificationStats first = VerifyPairs(&a, {});
  colmap::SetPRNGSeed(12345);
  for (int i = 0; i < 1000; ++i) colmap::RandomInteger(0, 100);
  const VerificationStats again = VerifyPairs(&b, {});
  ASSERT_GT(first.num_verified, 0u);
  EXPECT_EQ(first.num_verified, again.num_verified);
  EXPECT_EQ(first.num_inliers, again.num_inliers);
  for (const auto& [id1, id2] : a.ReadMatchedPairs()) {
    const auto ga = a.ReadTwoViewGeometry(id1, id2), gb = b.ReadTwoViewGeometry(id1, id2);
    ASSERT_EQ(ga.has_value(), gb.has_value());
    if (!ga) continue;
    ASSERT_EQ(ga->inlier_matches.size(), gb->inlier_matches.size()) << id1 << " " << id2;
    for (size_t k = 0; k < ga->inlier_matches.size(); ++k) {
      EXPECT_EQ(ga->inlier_matches[k].idx1, gb->inlier_matches[k].idx1);
      EXPECT_EQ(ga->inlier_matches[k].idx2, gb->inlier_matches[k].idx2);
    }
  }
}

TEST(SfmCommands, KnownPoseVerificationThenTriangulationMatchesColmap) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP();
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  auto r = RunCommand(Cgmatch("verify --database_path " + t.db + " --reference_path " + t.model));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());
  {
    ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
    EXPECT_EQ(db.NumVerifiedPairs(), 42u);
  }
  const std::string ours = t.dir.File("ours"), theirs = t.dir.File("theirs");
  r = RunCommand(Cgmatch("triangulate --database_path " + t.db + " --reference_path " + t.model + " --image_path " +
                         t.images + " --output_path " + ours));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::filesystem::create_directories(theirs);
  ASSERT_EQ(RunCommand("colmap point_triangulator --database_path " + t.db + " --image_path " + t.images +
                       " --input_path " + t.model + " --output_path " + theirs)
                .exit_code,
            0);
  const ModelStats a = AnalyzeModel(ours), b = AnalyzeModel(theirs);
  std::printf("triangulate: cgmatch %zu points %.3f px, colmap %zu points %.3f px\n", a.num_points,
              a.mean_reprojection_error, b.num_points, b.mean_reprojection_error);
  EXPECT_EQ(a.num_registered, 16u);
  EXPECT_NEAR(static_cast<double>(a.num_points), static_cast<double>(b.num_points), 0.01 * b.num_points);
  EXPECT_LT(a.mean_reprojection_error, 2.0);  // hloc's 4 px keypoint lattice (ColmapInterop.PointTri*).
}

TEST(SfmCommands, MapRegistersEveryImage) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  ASSERT_EQ(RunCommand(Cgmatch("verify --database_path " + t.db)).exit_code, 0);
  const auto r = RunCommand(Cgmatch("map --database_path " + t.db + " --image_path " + t.images + " --output_path " +
                                    t.dir.File("sparse")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::printf("%s", r.output.c_str());
  EXPECT_NE(r.output.find("16/16 images registered"), std::string::npos) << r.output;
}

TEST(SfmCommands, MapWithFixedIntrinsicsKeepsTheDatabaseCameras) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  ASSERT_EQ(RunCommand(Cgmatch("verify --database_path " + t.db)).exit_code, 0);
  const std::string out = t.dir.File("sparse");
  const auto r = RunCommand(Cgmatch("map --database_path " + t.db + " --image_path " + t.images + " --output_path " +
                                    out + " --refine_intrinsics 0 --abs_pose_min_num_inliers 15"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("16/16 images registered"), std::string::npos) << r.output;
  std::vector<double> expected;
  {
    ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
    const auto cameras = db.ReadCameras();
    ASSERT_EQ(cameras.size(), 1u);
    expected = cameras[0].params;
  }
  const ReferenceModel model = ReadReferenceModel(out + "/0");
  ASSERT_EQ(model.cameras.size(), 1u);
  ASSERT_EQ(model.cameras[0].params.size(), expected.size());
  for (size_t k = 0; k < expected.size(); ++k) EXPECT_EQ(model.cameras[0].params[k], expected[k]) << "param " << k;
  // The default (COLMAP's) refines them: the option is what keeps them.
  const std::string refined = t.dir.File("refined");
  ASSERT_EQ(RunCommand(Cgmatch("map --database_path " + t.db + " --image_path " + t.images + " --output_path " +
                               refined)).exit_code, 0);
  EXPECT_NE(ReadReferenceModel(refined + "/0").cameras[0].params[0], expected[0]);
}

TEST(SfmCommands, MapRefusesTooFewRegistrationInliers) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  const auto r = RunCommand(Cgmatch("map --database_path " + t.db + " --image_path " + t.images + " --output_path " +
                                    t.dir.File("sparse") + " --abs_pose_min_num_inliers 3"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("abs_pose_min_num_inliers must be >= 4"), std::string::npos) << r.output;
}

TEST(SfmCommands, CameraMismatchWithTheReferenceIsAClearError) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  testing::TempDir dir;
  const std::string db = dir.File("db.db");
  // Cameras from the image files (SIMPLE_RADIAL) while the model has PINHOLE.
  ASSERT_EQ(RunCommand(Cgmatch("database create --database_path " + db + " --image_path " + shared_dir)).exit_code, 0);
  const auto r = RunCommand(Cgmatch("triangulate --database_path " + db + " --reference_path " + shared_dir +
                                    "/colmap_gt_model --output_path " + dir.File("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("camera of image 'templeSR0001.png' differs"), std::string::npos) << r.output;
}

TEST(SfmCommands, UnverifiedDatabaseIsRefusedBeforeColmapCouldAbort) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleDatabase t(shared_dir, /*colmap_verify=*/false);
  const auto r = RunCommand(Cgmatch("triangulate --database_path " + t.db + " --reference_path " + t.model +
                                    " --output_path " + t.dir.File("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("no verified pairs (run cgmatch verify first)"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace cgmatch
