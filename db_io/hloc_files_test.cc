#include "db_io/hloc_files.h"
#include "db_io/hloc_import.h"

#include <gtest/gtest.h>

#include <filesystem>

#include <fstream>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

TEST(HlocFiles, PairKeyReplacesSlashesLikeHloc) {
  EXPECT_EQ(HlocPairKey("db/1.jpg", "query/night/2.jpg"), "db-1.jpg/query-night-2.jpg");
}

TEST(HlocFiles, HalfPixelConventionShift) {
  EXPECT_EQ(HlocToColmap({0, 0}).x, 0.5f);
  EXPECT_EQ(ColmapToHloc({0.5f, 1.5f}).y, 1.0f);
}

TEST(ConfidenceMapsFile, RoundTripAndRefusals) {
  TempDir dir;
  const std::string path = dir.File("confidence.h5");
  PairConfidence pair;
  pair.map0 = {3, 2, {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f}, 24, 16};
  pair.map1 = {2, 2, {0.9f, 0.8f, 0.7f, 0.6f}, 17, 15};
  pair.score = 0.625;
  {
    ConfidenceMapsFile file(path, ConfidenceMapsFile::Mode::kWrite);
    file.Write("db/a.jpg", "b.jpg", pair);
    PairConfidence short_map = pair;
    short_map.map1.values.pop_back();
    EXPECT_THROW(file.Write("db/a.jpg", "c.jpg", short_map), std::invalid_argument);
    EXPECT_FALSE(std::filesystem::exists(path));  // A temporary until Commit.
    file.Commit();
  }
  const ConfidenceMapsFile file(path, ConfidenceMapsFile::Mode::kRead);
  const auto read = file.Read("db/a.jpg", "b.jpg");
  ASSERT_TRUE(read);
  EXPECT_EQ(read->map0.width, 3);
  EXPECT_EQ(read->map0.height, 2);
  EXPECT_EQ(read->map0.values, pair.map0.values);
  EXPECT_EQ(read->map1.values, pair.map1.values);
  EXPECT_EQ(read->map1.image_width, 17);
  EXPECT_EQ(read->map1.image_height, 15);
  EXPECT_EQ(read->score, 0.625);
  EXPECT_FALSE(file.Read("db/a.jpg", "c.jpg"));  // The refused pair left nothing.
  EXPECT_FALSE(file.Read("b.jpg", "db/a.jpg"));
}

TEST(HlocFiles, AnImageWithoutKeypointsIsWrittenAsHlocWritesIt) {
  // hloc: keypoints of shape (0,) and an empty score (the shapes are checked against hloc's
  // recorded files by python.hloc_quantization); cgmatch reads it back as no keypoints.
  TempDir dir;
  {
    HlocFeaturesFile features(dir.File("features.h5"), HlocFeaturesFile::Mode::kWrite);
    features.Write("lonely/g.png", {});
    features.Commit();
  }
  HlocFeaturesFile features(dir.File("features.h5"), HlocFeaturesFile::Mode::kRead);
  ASSERT_TRUE(features.Contains("lonely/g.png"));
  const auto read = features.Read("lonely/g.png");
  EXPECT_TRUE(read.keypoints.empty());
  EXPECT_TRUE(read.scores.empty());
}

TEST(HlocFiles, FeaturesAndMatchesRoundTrip) {
  TempDir dir;
  {
    HlocFeaturesFile features(dir.File("features.h5"), HlocFeaturesFile::Mode::kWrite);
    features.Write("db/a.jpg", {{{1, 2}, {3, 4}, {5, 6}}, {0.1, 0.2, 0.3}});
    features.Write("b.jpg", {{{7, 8}}, {}});
    HlocMatchesFile matches(dir.File("matches.h5"), HlocMatchesFile::Mode::kWrite);
    matches.Write("db/a.jpg", "b.jpg", {{-1, 0, -1}, {0, 0.333f, 0}});
    features.Commit();
    matches.Commit();
  }
  HlocFeaturesFile features(dir.File("features.h5"), HlocFeaturesFile::Mode::kRead);
  EXPECT_TRUE(features.Contains("db/a.jpg"));
  EXPECT_FALSE(features.Contains("db/zzz.jpg"));
  const auto a = features.Read("db/a.jpg");
  ASSERT_EQ(a.keypoints.size(), 3u);
  EXPECT_EQ(a.keypoints[2].x, 5);
  EXPECT_EQ(a.scores[1], 0.2);
  EXPECT_TRUE(features.Read("b.jpg").scores.empty());

  HlocMatchesFile matches(dir.File("matches.h5"), HlocMatchesFile::Mode::kRead);
  std::vector<float> scores;
  const auto forward = matches.ReadPairs("db/a.jpg", "b.jpg", &scores);
  ASSERT_TRUE(forward);
  ASSERT_EQ(forward->size(), 1u);
  EXPECT_EQ((*forward)[0], std::make_pair(1u, 0u));
  EXPECT_NEAR(scores[0], 0.333f, 1e-3);  // float16 on disk.
  EXPECT_NE(scores[0], 0.333f);
  const auto reversed = matches.ReadPairs("b.jpg", "db/a.jpg", nullptr);
  ASSERT_TRUE(reversed);
  EXPECT_EQ((*reversed)[0], std::make_pair(0u, 1u));
  EXPECT_FALSE(matches.ReadPairs("b.jpg", "c.jpg", nullptr));

  const auto read = ReadHlocPairMatches(matches, {"b.jpg", "db/a.jpg"}, 1, 3);
  ASSERT_EQ(read.matches.size(), 1u);
  EXPECT_EQ(read.matches[0], (FeatureMatch{0, 1}));
  EXPECT_THROW(ReadHlocPairMatches(matches, {"b.jpg", "c.jpg"}, 1, 1), PairSourceError);
  EXPECT_THROW(ReadHlocPairMatches(matches, {"db/a.jpg", "b.jpg"}, 3, 0), PairSourceError);  // Beyond b's keypoints.
}

TEST(HlocFiles, RewritingAnImageReplacesItsDatasets) {
  TempDir dir;
  HlocFeaturesFile features(dir.File("f.h5"), HlocFeaturesFile::Mode::kWrite);
  features.Write("a", {{{1, 2}}, {1}});
  features.Write("a", {{{3, 4}, {5, 6}}, {1, 2}});
  EXPECT_EQ(features.Read("a").keypoints.size(), 2u);
}

TEST(HlocFiles, BadFilesAreClearErrors) {
  TempDir dir;
  EXPECT_THROW(HlocFeaturesFile(dir.File("missing.h5"), HlocFeaturesFile::Mode::kRead), std::runtime_error);
  std::ofstream(dir.File("junk.h5")) << "not hdf5";
  EXPECT_THROW(HlocFeaturesFile(dir.File("junk.h5"), HlocFeaturesFile::Mode::kRead), std::runtime_error);
  {
    HlocFeaturesFile f(dir.File("bad_scores.h5"), HlocFeaturesFile::Mode::kWrite);
    EXPECT_THROW(f.Write("a", {{{1, 2}}, {1, 2}}), std::invalid_argument);
  }
}

TEST(HlocFiles, NothingReachesTheFinalNameWithoutCommit) {
  TempDir dir;
  const std::string path = dir.File("features.h5");
  {
    HlocFeaturesFile features(path, HlocFeaturesFile::Mode::kWrite);
    features.Write("a", {{{1, 2}}, {1}});
    features.Commit();
  }
  {
    HlocFeaturesFile features(path, HlocFeaturesFile::Mode::kWrite);  // A new file...
    features.Write("b", {{{3, 4}}, {1}});
  }  // Not committed: as if the process stopped here.
  HlocFeaturesFile features(path, HlocFeaturesFile::Mode::kRead);
  EXPECT_TRUE(features.Contains("a"));
  EXPECT_FALSE(features.Contains("b"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

}  // namespace
}  // namespace cgmatch
