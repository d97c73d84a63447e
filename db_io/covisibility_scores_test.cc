#include "db_io/covisibility_scores.h"

#include <gtest/gtest.h>

#include <cmath>

#include "db_io/sqlite_handle.h"
#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

TEST(CovisibilityScores, KeepsScoresAcrossOpeningsAndRefusesAnotherScorer) {
  TempDir dir;
  const std::string path = dir.File("job.db");
  {
    ColmapDatabase db(path, ColmapDatabase::Mode::kCreateIfMissing);
    CovisibilityScores scores(&db, "cgmatch_tiny 640");
    EXPECT_TRUE(scores.ReadAll().empty());
    scores.Write({{ImagePairToPairId(1, 2), 0.25}, {ImagePairToPairId(3, 1), 0.75}});
  }
  ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
  {
    const CovisibilityScores scores(&db, "cgmatch_tiny 640");
    const auto all = scores.ReadAll();
    ASSERT_EQ(all.size(), 2u);
    EXPECT_EQ(all.at(ImagePairToPairId(2, 1)), 0.25);  // pair_id is unordered.
    EXPECT_EQ(all.at(ImagePairToPairId(1, 3)), 0.75);
  }
  EXPECT_THROW(CovisibilityScores(&db, "eloftr_full 640"), std::runtime_error);
  EXPECT_EQ(CovisibilityScores(&db, "cgmatch_tiny 640").ReadAll().size(), 2u);  // The refusal changed nothing.
  const CovisibilityScores replaced(&db, "eloftr_full 640", CovisibilityScores::Stored::kReplace);
  EXPECT_TRUE(replaced.ReadAll().empty());
  EXPECT_THROW(CovisibilityScores(&db, "cgmatch_tiny 640"), std::runtime_error);
}

TEST(CovisibilityScores, AFailedWriteLeavesNothing) {
  TempDir dir;
  ColmapDatabase db(dir.File("job.db"), ColmapDatabase::Mode::kCreateIfMissing);
  CovisibilityScores scores(&db, "s");
  // The second row violates NOT NULL (NaN binds as NULL in SQLite): the whole batch is rolled back.
  EXPECT_ANY_THROW(scores.Write({{ImagePairToPairId(1, 2), 0.5}, {ImagePairToPairId(1, 3), std::nan("")}}));
  EXPECT_TRUE(scores.ReadAll().empty());
}

}  // namespace
}  // namespace cgmatch
