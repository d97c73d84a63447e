#include "localization/localization_log.h"

#include <gtest/gtest.h>

#include <fstream>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

QueryResult Fallback() {
  QueryResult b;
  b.name = "q2.jpg";
  b.has_pose = b.used_fallback = true;
  b.fallback_image = "db.jpg";
  b.failure = "only 0 2D-3D correspondences, none, at all";
  b.pose.qvec = {0.5, 0.5, -0.5, 0.5};
  b.pose.tvec = {1.0 / 3.0, -2, 1e-9};
  return b;
}

TEST(LocalizationLog, RowsRoundTripWithPosesAndCommasInTheFailure) {
  TempDir dir;
  QueryResult a;
  a.name = "q1.jpg";
  a.has_pose = true;
  a.num_inliers = 42;
  a.seconds = 0.25;
  {
    LocalizationLog log(dir.File("log.csv"), false);
    log.Append(a);
    log.Append(Fallback());
  }
  const auto rows = LocalizationLog::Read(dir.File("log.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].name, "q1.jpg");
  EXPECT_FALSE(rows[0].used_fallback);
  EXPECT_EQ(rows[0].num_inliers, 42u);
  EXPECT_EQ(rows[1].fallback_image, "db.jpg");
  EXPECT_EQ(rows[1].failure, Fallback().failure);
  EXPECT_EQ(rows[1].pose.tvec, Fallback().pose.tvec);
  EXPECT_EQ(rows[1].pose.qvec, Fallback().pose.qvec);
}

TEST(LocalizationLog, ACutRowIsDroppedAndAppendingContinues) {
  TempDir dir;
  { LocalizationLog(dir.File("log.csv"), false).Append(Fallback()); }
  { std::ofstream(dir.File("log.csv"), std::ios::app) << "q3.jpg,localized,,3,0,10"; }  // Killed mid-row.
  EXPECT_EQ(LocalizationLog::Read(dir.File("log.csv")).size(), 1u);
  QueryResult next = Fallback();
  next.name = "q4.jpg";
  { LocalizationLog(dir.File("log.csv"), true).Append(next); }
  const auto rows = LocalizationLog::Read(dir.File("log.csv"));
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].name, "q4.jpg");
  std::ofstream(dir.File("other.csv")) << "name,x\n";
  EXPECT_THROW(LocalizationLog::Read(dir.File("other.csv")), std::runtime_error);
  EXPECT_THROW(LocalizationLog::Read(dir.File("missing.csv")), std::runtime_error);
}

}  // namespace
}  // namespace cgmatch
