// `cgmatch reconstruct` through the real binary on real images (six fountain-P11 views at their
// full 3072x2048, the shipped weights and every default): one command from a folder to a model, a SIGKILL in the middle
// of matching resumed with --resume, and the inputs it must refuse with one line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <util/bitmap.h>

#include "db_io/colmap_database.h"
#include "db_io/pairs.h"
#include "db_io/sqlite_handle.h"
#include "db_io/testing.h"
#include "localization/sfm.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::Cgmatch;
using testing::CgmatchKilledAfter;
using testing::ExpectOneLineError;
using testing::RunCommand;
using testing::TempDir;

// Six neighbouring fountain-P11 views, copied into a folder of their own; with
// `upside_down`, the fourth turned by 180 degrees (a camera held upside down).
std::string FountainViews(const TempDir& dir, const std::string& shared_dir, bool upside_down = false) {
  const std::string images = dir.File("images");
  fs::create_directories(images);
  for (int i = 0; i < 6; ++i) {
    const std::string name = "000" + std::to_string(i) + ".jpg";
    if (!upside_down || i != 3) {
      fs::copy_file(shared_dir + "/images/" + name, images + "/" + name);
      continue;
    }
    colmap::Bitmap view, turned;
    EXPECT_TRUE(view.Read(shared_dir + "/images/" + name, /*as_rgb=*/true));
    turned.Allocate(view.Width(), view.Height(), /*as_rgb=*/true);
    for (int y = 0; y < view.Height(); ++y) {
      for (int x = 0; x < view.Width(); ++x) {
        colmap::BitmapColor<uint8_t> color;
        view.GetPixel(x, y, &color);
        turned.SetPixel(view.Width() - 1 - x, view.Height() - 1 - y, color);
      }
    }
    EXPECT_TRUE(turned.Write(images + "/" + name));
  }
  return images;
}

// With every default: one view upside down registers too (the 180-degree turn is searched),
// and the six views, of one size and without EXIF, share one camera.
TEST(ReconstructCommand, AFolderBecomesAModelAndAKilledRunResumes) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  TempDir dir;
  const std::string images = FountainViews(dir, shared_dir, /*upside_down=*/true), out = dir.File("out");
  const std::string args = "reconstruct --image_path " + images + " --output_path " + out;
  // Killed while matching (the 15 pairs are scored first, then the kept ones matched).
  auto r = RunCommand(CgmatchKilledAfter(18, args));
  ASSERT_EQ(r.exit_code, 128 + 9) << r.output;  // The kill landed mid-run.
  EXPECT_FALSE(fs::exists(out + "/sparse"));
  // Without --resume the earlier run is not overwritten.
  ExpectOneLineError(RunCommand(Cgmatch(args)), out + " holds an earlier reconstruction: --resume continues it");
  r = RunCommand(Cgmatch(args + " --resume"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::is_directory(out + "/sparse/0"));
  const ModelStats model = AnalyzeModel(out + "/sparse/0");
  EXPECT_EQ(model.num_registered, 6u);
  EXPECT_GT(model.num_points, 500u);
  EXPECT_LT(model.mean_reprojection_error, 2.0);
  {
    ColmapDatabase db(out + "/database.db", ColmapDatabase::Mode::kOpenExisting);
    EXPECT_EQ(db.ReadImages().size(), 6u);
    EXPECT_EQ(db.ReadCameras().size(), 1u);
    EXPECT_GE(db.NumVerifiedPairs(), 5u);
    // Six images are within --auto_retrieval_above: every pair was scored by the pre-pass.
    EXPECT_EQ(db.CountRows("cgmatch_covisibility"), 15u);
    EXPECT_FALSE(db.connection().TableExists("cgmatch_global_descriptors"));
  }
  // A finished run resumed again does nothing but report.
  r = RunCommand(Cgmatch(args + " --resume"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(AnalyzeModel(out + "/sparse/0").num_registered, 6u);
  // Other options than the interrupted run's are refused.
  ExpectOneLineError(RunCommand(Cgmatch(args + " --resume --keep_top_k 2")), "the earlier run had other options");
}

// `--pairs auto` above --auto_retrieval_above images is `--pairs retrieval`.
TEST(ReconstructCommand, RetrievalPairsEachImageWithItsMostSimilar) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  TempDir dir;
  const std::string images = FountainViews(dir, shared_dir), out = dir.File("out");
  const auto r = RunCommand(Cgmatch("reconstruct --image_path " + images + " --output_path " + out +
                                    " --auto_retrieval_above 5 --retrieval_num_matched 2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Each image's two most similar, (a, b) and (b, a) once: fewer than the 15 of every pair.
  const auto pairs = ReadPairsFile(out + "/pairs.txt", {});
  EXPECT_GE(pairs.size(), 6u);
  EXPECT_LE(pairs.size(), 12u);
  const ModelStats model = AnalyzeModel(out + "/sparse/0");
  EXPECT_EQ(model.num_registered, 6u);
  // The descriptors are kept in the run's database.
  ColmapDatabase db(out + "/database.db", ColmapDatabase::Mode::kOpenExisting);
  SqliteStatement count(db.connection(), "SELECT count(*) FROM cgmatch_global_descriptors;");
  ASSERT_TRUE(count.Step());
  EXPECT_EQ(count.ColumnInt64(0), 6);
  EXPECT_FALSE(db.connection().TableExists("cgmatch_covisibility"));  // No pre-pass.
}

TEST(ReconstructCommand, FoldersWithoutUsableImagesAreOneLineErrors) {
  TempDir dir;
  fs::create_directories(dir.File("empty"));
  ExpectOneLineError(RunCommand(Cgmatch("reconstruct --image_path " + dir.File("empty") + " --output_path " +
                                        dir.File("out1"))),
                     dir.File("empty") + ": no images");
  fs::create_directories(dir.File("broken"));
  std::ofstream(dir.File("broken/a.png")) << "not a png";
  std::ofstream(dir.File("broken/b.png")) << "not a png either";
  ExpectOneLineError(RunCommand(Cgmatch("reconstruct --image_path " + dir.File("broken") + " --output_path " +
                                        dir.File("out2"))),
                     "a.png");
  ExpectOneLineError(RunCommand(Cgmatch("reconstruct --image_path " + dir.File("nothere") + " --output_path " +
                                        dir.File("out3"))),
                     dir.File("nothere") + ": not a folder of images");
}

}  // namespace
}  // namespace cgmatch
