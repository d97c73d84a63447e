// cgmatch's databases and COLMAP 4's, through the real COLMAP 4.2.1 binary (Debian sid's,
// in the root scripts/install_colmap4.sh makes; scripts/colmap4 runs it), mirroring what the
// COLMAP 3.8 tests check: a cgmatch database verified, triangulated with known poses and
// mapped from scratch, with 3.8's bounds; cgmatch reading back what 4.2.1 migrated and the
// models it wrote (binary and text, rigs and frames); databases 4.2.1 created, filled by
// cgmatch and mapped by 4.2.1. Skipped with one line where the root is not installed; under
// CI (CI=true) that is a failure.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "localization/evaluation/localization_evaluation.h"
#include "localization/synthetic/synthetic_scene.h"
#include "tests/integration_util.h"
#include "tests/temple_database.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::CanonicalDump;
using testing::Cgmatch;
using testing::CommandResult;
using testing::ModelStat;
using testing::RunCommand;
using testing::TempDir;
using testing::TempleDatabase;

const std::string kColmap4 = std::string(CGMATCH_SOURCE_DIR) + "/scripts/colmap4";

bool Colmap4Installed() {
  const char* root = std::getenv("CGMATCH_COLMAP4_ROOT");
  return fs::exists(std::string(root ? root : "/opt/cgmatch/colmap-4-sid") + "/.cgmatch-colmap4-complete");
}

#define CGMATCH_REQUIRE_COLMAP4()                                                                          \
  if (!Colmap4Installed()) {                                                                               \
    const char* ci = std::getenv("CI");                                                                    \
    if (ci && std::string(ci) == "true") FAIL() << "no COLMAP 4 root under CI (scripts/install_colmap4.sh)"; \
    GTEST_SKIP() << "no COLMAP 4 root: run scripts/install_colmap4.sh (as root, needs Debian's archive)";   \
  }

CommandResult Colmap4(const std::string& args) { return RunCommand(kColmap4 + " " + args); }

// model_analyzer's figures of a model written by COLMAP 4.
std::string Analyze(const std::string& model) {
  const auto r = Colmap4("model_analyzer --path " + model);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.output;
}

// COLMAP 4's own verification of a database's pairs (4.x spells the GPU flag this way).
void VerifyWithColmap4(const TempleDatabase& t) {
  const auto r = Colmap4("matches_importer --database_path " + t.db + " --match_list_path " + t.pairs +
                         " --match_type pairs --FeatureMatching.use_gpu 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
}

TEST(Colmap4Interop, VerifiesTriangulatesAndMapsACgmatchDatabase) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP4();
  TempleDatabase t(shared_dir, false);
  VerifyWithColmap4(t);
  {
    ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
    EXPECT_EQ(db.Flavour(), SchemaFlavour::kColmap4);  // 4.2.1 migrated it on opening.
    EXPECT_GE(db.NumVerifiedPairs(), 40u);
  }
  // Known poses (the 3.8 test's bound for hloc's lattice: 2 px).
  const std::string triangulated = t.dir.File("triangulated");
  fs::create_directories(triangulated);
  auto r = Colmap4("point_triangulator --database_path " + t.db + " --image_path " + t.images + " --input_path " +
                   t.model + " --output_path " + triangulated);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string stats = Analyze(triangulated);
  std::printf("COLMAP 4.2.1 point_triangulator: %.0f points, %.3f px\n", ModelStat(stats, "Points"),
              ModelStat(stats, "Mean reprojection error"));
  EXPECT_GT(ModelStat(stats, "Points"), 2000);
  EXPECT_LT(ModelStat(stats, "Mean reprojection error"), 2.0);
  // From scratch.
  const std::string sparse = t.dir.File("sparse");
  fs::create_directories(sparse);
  r = Colmap4("mapper --database_path " + t.db + " --image_path " + t.images + " --output_path " + sparse +
              " --Mapper.num_threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  stats = Analyze(sparse + "/0");
  std::printf("COLMAP 4.2.1 mapper: %.0f registered images, %.3f px\n", ModelStat(stats, "Registered images"),
              ModelStat(stats, "Mean reprojection error"));
  EXPECT_GE(ModelStat(stats, "Registered images"), 14);
  EXPECT_LT(ModelStat(stats, "Mean reprojection error"), 2.0);
  // The model 4.2.1 wrote (rigs.bin, frames.bin), binary and as text, read back by cgmatch.
  ASSERT_TRUE(fs::exists(sparse + "/0/frames.bin"));
  r = RunCommand(Cgmatch("evaluate model --model_path " + sparse + "/0 --gt " + t.model));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const std::string text = t.dir.File("text");
  fs::create_directories(text);
  ASSERT_EQ(Colmap4("model_converter --input_path " + triangulated + " --output_path " + text + " --output_type TXT")
                .exit_code,
            0);
  ASSERT_TRUE(fs::exists(text + "/frames.txt"));
  r = RunCommand(Cgmatch("database create --database_path " + t.dir.File("from_text.db") + " --reference_path " + text));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cgmatch("triangulate --database_path " + t.db + " --reference_path " + text + " --output_path " +
                         t.dir.File("ours")));
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST(Colmap4Interop, CgmatchReadsBackTheDatabaseColmap4Migrated) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP4();
  TempleDatabase t(shared_dir, false);
  std::string before;
  {
    ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
    before = CanonicalDump(db);
  }
  ASSERT_EQ(RunCommand(Cgmatch("export-hloc --database_path " + t.db + " --output_path " + t.dir.File("hloc38")))
                .exit_code,
            0);
  VerifyWithColmap4(t);
  {
    ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
    EXPECT_EQ(db.Flavour(), SchemaFlavour::kColmap4);
    EXPECT_EQ(CanonicalDump(db), before);  // Keypoints and matches as cgmatch wrote them.
  }
  auto r = RunCommand(Cgmatch("database info --database_path " + t.db));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  // --resume of the finished job: nothing to do, nothing changed.
  r = RunCommand(Cgmatch("import-matches --database_path " + t.db + " --matches_path " + t.matches + " --resume"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  {
    ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
    EXPECT_EQ(CanonicalDump(db), before);
  }
  r = RunCommand(Cgmatch("export-hloc --database_path " + t.db + " --output_path " + t.dir.File("hloc4")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const HlocFeaturesFile a(t.dir.File("hloc38/features.h5"), HlocFeaturesFile::Mode::kRead);
  const HlocFeaturesFile b(t.dir.File("hloc4/features.h5"), HlocFeaturesFile::Mode::kRead);
  ColmapDatabase db(t.db, ColmapDatabase::Mode::kOpenExisting);
  for (const auto& image : db.ReadImages()) {
    const auto fa = a.Read(image.name), fb = b.Read(image.name);
    ASSERT_EQ(fa.keypoints.size(), fb.keypoints.size()) << image.name;
    for (size_t i = 0; i < fa.keypoints.size(); ++i) {
      ASSERT_EQ(fa.keypoints[i].x, fb.keypoints[i].x);
      ASSERT_EQ(fa.keypoints[i].y, fb.keypoints[i].y);
    }
    EXPECT_EQ(fa.scores, fb.scores) << image.name;
  }
}

TEST(Colmap4Interop, DatabasesColmap4CreatedAreFilledByCgmatchAndMapped) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP4();
  // The synthetic matches of the temple fixture (the GT cameras' projections).
  TempleDatabase t(shared_dir, false);
  const std::string images = t.dir.File("images");
  fs::create_directories(images);
  for (const auto& entry : fs::directory_iterator(shared_dir)) {
    if (entry.path().extension() == ".png") fs::copy_file(entry.path(), images + "/" + entry.path().filename().string());
  }
  for (const std::string how : {"database_creator", "feature_extractor"}) {
    const std::string db = t.dir.File(how + ".db"), sparse = t.dir.File(how + "_sparse");
    auto r = how == "database_creator"
                 ? Colmap4("database_creator --database_path " + db)
                 : Colmap4("feature_extractor --database_path " + db + " --image_path " + images +
                           " --FeatureExtraction.use_gpu 0 --FeatureExtraction.num_threads 2 --ImageReader.single_camera 1");
    ASSERT_EQ(r.exit_code, 0) << how << "\n" << r.output;
    // Into a database with SIFT features cgmatch refuses without --overwrite, then replaces them.
    const std::string import = "import-matches --database_path " + db + " --image_path " + images + " --matches_path " +
                               t.matches;
    if (how == "feature_extractor") {
      r = RunCommand(Cgmatch(import));
      EXPECT_EQ(r.exit_code, 1) << r.output;
      r = RunCommand(Cgmatch(import + " --overwrite"));
    } else {
      r = RunCommand(Cgmatch(import));
    }
    ASSERT_EQ(r.exit_code, 0) << how << "\n" << r.output;
    {
      ColmapDatabase ours(db, ColmapDatabase::Mode::kOpenExisting);
      EXPECT_EQ(ours.Flavour(), SchemaFlavour::kColmap4) << how;
    }
    r = Colmap4("matches_importer --database_path " + db + " --match_list_path " + t.pairs +
                " --match_type pairs --FeatureMatching.use_gpu 0");
    ASSERT_EQ(r.exit_code, 0) << how << "\n" << r.output;
    fs::create_directories(sparse);
    r = Colmap4("mapper --database_path " + db + " --image_path " + images + " --output_path " + sparse +
                " --Mapper.num_threads 2");
    ASSERT_EQ(r.exit_code, 0) << how << "\n" << r.output;
    const std::string stats = Analyze(sparse + "/0");
    std::printf("COLMAP 4.2.1 %s database filled by cgmatch: %.0f registered images, %.3f px\n", how.c_str(),
                ModelStat(stats, "Registered images"), ModelStat(stats, "Mean reprojection error"));
    EXPECT_EQ(ModelStat(stats, "Registered images"), 16) << how;
  }
}

TEST(Colmap4Interop, LocalizesAgainstAMapColmap4Triangulated) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  CGMATCH_REQUIRE_COLMAP4();
  TempDir dir;
  const std::string gt = shared_dir + "/colmap_gt_model", split = dir.File("split"), db = dir.File("db.db"),
                    pairs = dir.File("pairs.txt"), matches = dir.File("matches.txt"), map = dir.File("map4");
  auto run = [](const std::string& args) {
    const auto r = RunCommand(Cgmatch(args));
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.output;
  };
  SyntheticMatchOptions options;
  options.num_points = 4000;
  options.noise_px = 0.5;
  options.outlier_ratio = 0.2;
  options.seed = 1;
  run("split-model --model_path " + gt + " --query_names templeSR0004.png,templeSR0011.png --output_path " + split);
  run("database create --database_path " + db + " --reference_path " + split + "/reference");
  run("pairs sequential --database_path " + db + " --window 3 --output_path " + pairs);
  WriteRawMatchesText(matches, SynthesizeMatches(gt, ReadPairsFile(pairs, {}), options));
  run("import-matches --database_path " + db + " --matches_path " + matches);
  ASSERT_FALSE(::testing::Test::HasFailure());
  ASSERT_EQ(Colmap4("matches_importer --database_path " + db + " --match_list_path " + pairs +
                    " --match_type pairs --FeatureMatching.use_gpu 0")
                .exit_code,
            0);
  fs::create_directories(map);
  auto r = Colmap4("point_triangulator --database_path " + db + " --image_path " + shared_dir + " --input_path " +
                   split + "/reference --output_path " + map);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_TRUE(fs::exists(map + "/rigs.bin"));  // COLMAP 4's model, with rigs and frames.
  const std::string loc = dir.File("loc_matches.txt"), poses = dir.File("poses.txt");
  WriteRawMatchesText(loc, SynthesizeMatches(gt, ReadPairsFile(split + "/pairs_loc.txt", {}), options));
  r = RunCommand(Cgmatch("localize --reference_path " + map + " --queries " + split + "/queries_with_intrinsics.txt" +
                         " --pairs " + split + "/pairs_loc.txt --matches_path " + loc + " --output_path " + poses));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto localized = ReadPoses(poses);
  const auto truth = ReadGroundTruthPoses(gt);
  for (const char* name : {"templeSR0004.png", "templeSR0011.png"}) {
    ASSERT_TRUE(localized.count(name)) << name;
    const PoseError e = ComparePoses(localized.at(name), truth.at(name));
    EXPECT_LT(e.position, 1e-3) << name;  // The 3.8 map's bounds (LocalizeCommand tests).
    EXPECT_LT(e.rotation_deg, 0.1) << name;
  }
}

}  // namespace
}  // namespace cgmatch
