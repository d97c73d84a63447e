#include "db_io/hloc_import.h"

#include <gtest/gtest.h>

#include "db_io/camera_models.h"
#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::CanonicalDump;
using testing::TempDir;

void WriteFiles(const std::string& dir, float shift) {
  HlocFeaturesFile features(dir + "/features.h5", HlocFeaturesFile::Mode::kWrite);
  features.Write("a.png", {{{1 + shift, 2}, {3, 4}, {5, 6}}, {0.5, 0.25, 1.0}});
  features.Write("b.png", {{{7, 8}, {9, 10}}, {}});
  features.Write("c.png", {{}, {}});  // No keypoints.
  HlocMatchesFile matches(dir + "/matches.h5", HlocMatchesFile::Mode::kWrite);
  matches.Write("b.png", "a.png", {{2, 0}, {0.5f, 0.75f}});  // b0-a2, b1-a0.
  matches.Write("a.png", "c.png", {{}, {}});
  features.Commit();
  matches.Commit();
}

void AddImages(ColmapDatabase& db) {
  const camera_t camera = db.AddCamera(CameraFromImageSize("SIMPLE_RADIAL", 64, 48, std::nullopt));
  for (const char* name : {"a.png", "b.png", "c.png"}) db.AddImage(name, camera);
}

const std::vector<ImagePair> kPairs = {{"b.png", "a.png"}, {"a.png", "c.png"}};

TEST(HlocImport, ImportsKeypointsAndMatchesAsTheyAre) {
  TempDir dir;
  WriteFiles(dir.path().string(), 0);
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  const auto stats = ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), kPairs, {});
  EXPECT_EQ(stats.num_images_written, 3u);
  EXPECT_EQ(stats.num_matches_written, 2u);
  const image_t a = db.FindImage("a.png")->image_id, b = db.FindImage("b.png")->image_id;
  const auto ka = db.ReadKeypoints(a);
  ASSERT_EQ(ka.size(), 3u);
  EXPECT_EQ(ka[0].x, 1.5f);  // hloc (1, 2) -> COLMAP (1.5, 2.5).
  EXPECT_EQ(db.NumKeypoints(db.FindImage("c.png")->image_id), 0u);
  EXPECT_EQ(ReadHlocKeypoints(db, a)[1].score, 0.25);
  // COLMAP keeps the pair as (a, b): a's keypoint first.
  const auto m = db.ReadMatches(a, b);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], (FeatureMatch{0, 1}));
  EXPECT_EQ(m[1], (FeatureMatch{2, 0}));
  EXPECT_EQ(ReadPairImage0(db, a, b), b);  // The pair list's orientation, for export.
  EXPECT_TRUE(db.ExistsMatches(a, db.FindImage("c.png")->image_id));
}

TEST(HlocImport, ResumeKeepsWhatMatchesTheFilesAndRefusesWhatDoesNot) {
  TempDir dir;
  WriteFiles(dir.path().string(), 0);
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), kPairs, {});
  const std::string before = CanonicalDump(db);
  MatchImportOptions resume;
  resume.resume = true;
  const auto again = ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), kPairs, resume);
  EXPECT_EQ(again.num_images_written, 0u);
  EXPECT_EQ(again.num_pairs_resumed, 2u);
  EXPECT_SAME_DUMP(CanonicalDump(db), before);
  // Other files: --resume does not take the database's keypoints for theirs.
  WriteFiles(dir.path().string(), 0.25f);
  EXPECT_THROW(ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), kPairs, resume),
               std::runtime_error);
  EXPECT_THROW(ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), kPairs, {}), std::runtime_error);
  resume.overwrite = true;
  const auto replaced = ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), kPairs, resume);
  EXPECT_EQ(replaced.num_images_written, 1u);  // Only a.png changed.
  EXPECT_EQ(db.ReadKeypoints(db.FindImage("a.png")->image_id)[0].x, 1.75f);
  EXPECT_EQ(db.ReadMatches(db.FindImage("a.png")->image_id, db.FindImage("b.png")->image_id).size(), 2u);
}

TEST(HlocImport, AMissingPairIsAnErrorOrSkipped) {
  TempDir dir;
  WriteFiles(dir.path().string(), 0);
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  const std::vector<ImagePair> pairs = {{"b.png", "a.png"}, {"b.png", "c.png"}};
  EXPECT_THROW(ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), pairs, {}), PairSourceError);
  MatchImportOptions skip;
  skip.skip_failed_pairs = true;
  skip.resume = true;
  const auto stats = ImportHlocFiles(&db, dir.File("features.h5"), dir.File("matches.h5"), pairs, skip);
  EXPECT_EQ(stats.num_pairs_failed, 1u);
  EXPECT_EQ(stats.num_pairs_resumed, 1u);
}

}  // namespace
}  // namespace cgmatch
