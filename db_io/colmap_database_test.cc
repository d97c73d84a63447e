#include "db_io/colmap_database.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

struct Fixture {
  TempDir dir;
  ColmapDatabase db{dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing};
  image_t a = 0, b = 0, c = 0;
  Fixture() {
    const camera_t cam = db.AddCamera(CameraFromImageSize("SIMPLE_RADIAL", 640, 480, std::nullopt));
    a = db.AddImage("a.jpg", cam);
    b = db.AddImage("sub/b.jpg", cam);
    c = db.AddImage("c.jpg", cam);
  }
};

TEST(ColmapDatabase, CreatesColmap38Schema) {
  Fixture f;
  EXPECT_EQ(f.db.Flavour(), SchemaFlavour::kColmap38);
  for (const char* table : {"cameras", "images", "keypoints", "descriptors", "matches", "two_view_geometries"}) {
    EXPECT_TRUE(f.db.connection().TableExists(table)) << table;
  }
  EXPECT_TRUE(f.db.connection().ColumnExists("images", "prior_qw"));
  const auto images = f.db.ReadImages();
  ASSERT_EQ(images.size(), 3u);
  EXPECT_EQ(images[1].name, "sub/b.jpg");
  EXPECT_EQ(f.db.FindImage("c.jpg")->image_id, f.c);
  EXPECT_FALSE(f.db.FindImage("nope.jpg"));
  EXPECT_THROW(f.db.AddImage("a.jpg", 1), std::invalid_argument);
}

TEST(ColmapDatabase, CamerasRoundTripWithExplicitIds) {
  TempDir dir;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  Camera cam = CameraFromParams("OPENCV", 100, 50, {1, 2, 3, 4, 5, 6, 7, 8});
  cam.camera_id = 17;
  EXPECT_EQ(db.AddCamera(cam), 17u);
  const auto read = db.ReadCamera(17);
  ASSERT_TRUE(read);
  EXPECT_EQ(read->model_id, 4);
  EXPECT_EQ(read->width, 100u);
  EXPECT_EQ(read->params, cam.params);
  EXPECT_TRUE(read->has_prior_focal_length);
  EXPECT_EQ(db.AddImage("x.png", 17, 42), 42u);
}

TEST(ColmapDatabase, KeypointsRoundTrip) {
  Fixture f;
  const std::vector<Keypoint> kps = {{0.5f, 0.5f}, {639.5f, 479.5f}};
  f.db.WriteKeypoints(f.a, kps);
  EXPECT_TRUE(f.db.ExistsKeypoints(f.a));
  EXPECT_FALSE(f.db.ExistsKeypoints(f.b));
  const auto read = f.db.ReadKeypoints(f.a);
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[1].x, 639.5f);
  EXPECT_EQ(f.db.NumKeypoints(f.a), 2u);
}

TEST(ColmapDatabase, MatchesAreStoredSwappedWhenIdsDescend) {
  Fixture f;
  f.db.WriteMatches(f.c, f.a, {{10, 1}, {11, 2}});  // c > a: stored as (a, c) with columns swapped.
  SqliteStatement stmt(f.db.connection(), "SELECT pair_id, data FROM matches;");
  ASSERT_TRUE(stmt.Step());
  EXPECT_EQ(static_cast<uint64_t>(stmt.ColumnInt64(0)), ImagePairToPairId(f.a, f.c));
  Blob blob{2, 2, stmt.ColumnBlob(1)};
  EXPECT_EQ(MatchesFromBlob(blob, "m"), (std::vector<FeatureMatch>{{1, 10}, {2, 11}}));
  EXPECT_EQ(f.db.ReadMatches(f.c, f.a), (std::vector<FeatureMatch>{{10, 1}, {11, 2}}));
  EXPECT_EQ(f.db.ReadMatches(f.a, f.c), (std::vector<FeatureMatch>{{1, 10}, {2, 11}}));
  EXPECT_TRUE(f.db.ExistsMatches(f.a, f.c));
  EXPECT_FALSE(f.db.ExistsMatches(f.a, f.b));
}

TEST(ColmapDatabase, TwoViewGeometryInvertsWhenSwapped) {
  Fixture f;
  TwoViewGeometry g;
  g.config = TwoViewConfig::kCalibrated;
  g.inlier_matches = {{3, 4}};
  g.F = {1, 2, 3, 4, 5, 6, 7, 8, 10};
  g.H = {2, 0, 1, 0, 2, 0, 0, 0, 1};
  const double s = std::sqrt(0.5);
  g.qvec = {s, 0, 0, s};  // 90 degrees about z.
  g.tvec = {1, 0, 0};
  f.db.WriteTwoViewGeometry(f.c, f.a, g);
  const auto back = f.db.ReadTwoViewGeometry(f.c, f.a);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->config, TwoViewConfig::kCalibrated);
  EXPECT_EQ(back->inlier_matches, g.inlier_matches);
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR(back->F[i], g.F[i], 1e-12);
    EXPECT_NEAR(back->H[i], g.H[i], 1e-12);
  }
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back->tvec[i], g.tvec[i], 1e-12);
  const auto forward = f.db.ReadTwoViewGeometry(f.a, f.c);
  EXPECT_EQ(forward->inlier_matches, (std::vector<FeatureMatch>{{4, 3}}));
  EXPECT_EQ(forward->F[1], g.F[3]);         // Transposed.
  EXPECT_NEAR(forward->H[0], 0.5, 1e-12);   // Inverse.
  EXPECT_NEAR(forward->H[2], -0.5, 1e-12);
  // Inverse pose of (R = Rz(90), t = x): t' = -R^T t = (0, 1, 0).
  EXPECT_NEAR(forward->tvec[0], 0, 1e-12);
  EXPECT_NEAR(forward->tvec[1], 1, 1e-12);
  EXPECT_EQ(f.db.NumVerifiedPairs(), 1u);
}

TEST(ColmapDatabase, DeleteFeaturesRemovesOnlyThatImagesRows) {
  Fixture f;
  for (image_t id : {f.a, f.b, f.c}) f.db.WriteKeypoints(id, {{1, 1}});
  f.db.WriteMatches(f.a, f.b, {{0, 0}});
  f.db.WriteMatches(f.b, f.c, {{0, 0}});
  f.db.WriteMatches(f.a, f.c, {{0, 0}});
  f.db.WriteTwoViewGeometry(f.b, f.c, TwoViewGeometry{});
  f.db.DeleteFeatures(f.b);
  EXPECT_FALSE(f.db.ExistsKeypoints(f.b));
  EXPECT_TRUE(f.db.ExistsKeypoints(f.a));
  EXPECT_FALSE(f.db.ExistsMatches(f.a, f.b));
  EXPECT_FALSE(f.db.ExistsMatches(f.b, f.c));
  EXPECT_TRUE(f.db.ExistsMatches(f.a, f.c));
  EXPECT_EQ(f.db.CountRows("two_view_geometries"), 0u);
}

// The layout COLMAP 4.x writes (rigs, frames, pose_priors, images without priors,
// descriptors with a type column), with rows of its own that must survive untouched.
TEST(ColmapDatabase, KeepsNewerSchemasAndTheirRows) {
  TempDir dir;
  const std::string path = dir.File("colmap4.db");
  {
    SqliteConnection raw(path, true);
    raw.Execute(R"SQL(
      CREATE TABLE rigs (rig_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, ref_sensor_id INTEGER NOT NULL, ref_sensor_type INTEGER NOT NULL);
      CREATE TABLE rig_sensors (rig_id INTEGER NOT NULL, sensor_id INTEGER NOT NULL, sensor_type INTEGER NOT NULL, sensor_from_rig BLOB);
      CREATE TABLE cameras (camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, model INTEGER NOT NULL, width INTEGER NOT NULL, height INTEGER NOT NULL, params BLOB, prior_focal_length INTEGER NOT NULL);
      CREATE TABLE frames (frame_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, rig_id INTEGER NOT NULL);
      CREATE TABLE frame_data (frame_id INTEGER NOT NULL, data_id INTEGER NOT NULL, sensor_id INTEGER NOT NULL, sensor_type INTEGER NOT NULL);
      CREATE TABLE images (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, name TEXT NOT NULL UNIQUE, camera_id INTEGER NOT NULL);
      CREATE TABLE pose_priors (pose_prior_id INTEGER PRIMARY KEY NOT NULL, corr_data_id INTEGER NOT NULL, corr_sensor_id INTEGER NOT NULL, corr_sensor_type INTEGER NOT NULL, position BLOB, position_covariance BLOB, coordinate_system INTEGER NOT NULL);
      CREATE TABLE keypoints (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB);
      CREATE TABLE descriptors (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, type INTEGER NOT NULL, data BLOB);
      CREATE TABLE matches (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB);
      CREATE TABLE two_view_geometries (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, config INTEGER NOT NULL, F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);
      INSERT INTO cameras VALUES (1, 1, 640, 480, x'', 0);
      INSERT INTO rigs VALUES (1, 1, 0);
      INSERT INTO frames VALUES (1, 1);
      INSERT INTO frame_data VALUES (1, 1, 1, 0);
      INSERT INTO images VALUES (1, 'theirs.jpg', 1);
      INSERT INTO pose_priors VALUES (1, 1, 1, 0, x'00', x'00', 0);
      INSERT INTO descriptors VALUES (1, 0, 128, 0, x'');
    )SQL");
  }
  ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
  EXPECT_EQ(db.Flavour(), SchemaFlavour::kColmap4);
  const image_t ours = db.AddImage("ours.jpg", 1);
  db.WriteKeypoints(ours, {{1, 2}});
  db.WriteMatches(1, ours, {});
  EXPECT_EQ(db.CountRows("pose_priors"), 1u);
  EXPECT_EQ(db.CountRows("descriptors"), 1u);
  EXPECT_EQ(db.CountRows("rigs"), 1u);       // The camera's rig is reused.
  EXPECT_EQ(db.CountRows("frames"), 2u);     // One frame per image.
  SqliteStatement fd(db.connection(), "SELECT frame_id, sensor_id FROM frame_data WHERE data_id = ?;");
  fd.BindInt64(1, ours);
  ASSERT_TRUE(fd.Step());
  EXPECT_EQ(fd.ColumnInt64(0), 2);
  EXPECT_EQ(fd.ColumnInt64(1), 1);
  EXPECT_EQ(db.connection().IntegrityCheck(), "ok");
}

TEST(ColmapDatabase, RejectsFilesThatAreNotColmapDatabases) {
  TempDir dir;
  EXPECT_THROW(ColmapDatabase(dir.File("missing.db"), ColmapDatabase::Mode::kOpenExisting), DatabaseError);
  {
    SqliteConnection other(dir.File("other.db"), true);
    other.Execute("CREATE TABLE unrelated (x INTEGER);");
  }
  EXPECT_THROW(ColmapDatabase(dir.File("other.db"), ColmapDatabase::Mode::kOpenExisting), DatabaseError);
  {
    std::ofstream garbage(dir.File("garbage.db"));
    garbage << "this is not an SQLite file at all, just some text that is long enough";
  }
  EXPECT_THROW(ColmapDatabase(dir.File("garbage.db"), ColmapDatabase::Mode::kCreateIfMissing), DatabaseError);
}

// Every import or match job creates its database in its first moments: a kill there must
// leave no file or a whole schema, never a file that a resumed run or COLMAP would call
// "not a COLMAP database".
TEST(ColmapDatabase, AKilledCreationLeavesNoDatabaseOrAWholeOne) {
  namespace fs = std::filesystem;
  TempDir dir;
  const std::string path = dir.File("created.db");
  auto start_creating = [&] {
    const pid_t child = fork();
    if (child == 0) {
      try {
        ColmapDatabase db(path, ColmapDatabase::Mode::kCreateIfMissing);
      } catch (...) {
        _exit(1);  // Never back into the test runner from the child.
      }
      _exit(0);
    }
    return child;
  };
  auto remove_all = [&] {
    for (const auto& entry : fs::directory_iterator(dir.path())) fs::remove(entry.path());
  };
  // The kill moments cover a whole creation, fork included, as this machine times it.
  const auto begin = std::chrono::steady_clock::now();
  const pid_t timed = start_creating();
  ASSERT_GT(timed, 0);
  waitpid(timed, nullptr, 0);
  const double full_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - begin).count();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // 60 kills, more if a loaded machine's timing put too few on either side of the creation:
  // then the window of kill moments widens (creations got slower) or narrows (faster).
  double window_us = 1.2 * full_us;
  int none = 0, whole = 0;
  for (int k = 0; k < 60 || (k < 400 && std::min(none, whole) < 3); ++k) {
    if (k >= 60 && k % 20 == 0) window_us *= whole < 3 ? 1.5 : none < 3 ? 0.67 : 1.0;
    remove_all();
    const double delay_us = window_us * unit(rng);
    const pid_t child = start_creating();
    ASSERT_GT(child, 0);
    std::this_thread::sleep_for(std::chrono::duration<double, std::micro>(delay_us));
    kill(child, SIGKILL);
    waitpid(child, nullptr, 0);
    if (!fs::exists(path)) {
      ++none;
      continue;
    }
    ++whole;
    EXPECT_NO_THROW(ColmapDatabase(path, ColmapDatabase::Mode::kOpenExisting))
        << "killed " << delay_us << " us into a creation of " << full_us << " us";
  }
  EXPECT_GE(none, 3);
  EXPECT_GE(whole, 3);
}

TEST(ColmapDatabase, ReportsALockHeldByAnotherConnection) {
  Fixture f;
  SqliteConnection other(f.dir.File("db.db"), false, 0);
  other.Execute("BEGIN EXCLUSIVE;");
  try {
    SqliteConnection impatient(f.dir.File("db.db"), false, 50);
    SqliteTransaction txn(impatient);
    FAIL() << "expected a lock error";
  } catch (const DatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("locked by another process"), std::string::npos) << e.what();
  }
  other.Execute("ROLLBACK;");
}

TEST(ColmapDatabase, ErrorsAreOneLineAndSayWhatIsWrong) {
  Fixture f;
  f.db.connection().Execute("PRAGMA query_only = 1;");  // Read-only, also for root.
  try {
    f.db.connection().Execute("CREATE TABLE IF NOT EXISTS t1\n  (a INTEGER);\nCREATE TABLE t2\n  (b INTEGER);\n"
                              "CREATE TABLE t3 (c INTEGER, d INTEGER, e INTEGER, f INTEGER, g INTEGER, h INTEGER);");
    FAIL() << "expected a read-only error";
  } catch (const DatabaseError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    EXPECT_EQ(message.rfind(f.dir.File("db.db") + ": database is read-only (", 0), 0u) << message;
    EXPECT_NE(message.find("[CREATE TABLE IF NOT EXISTS t1 (a INTEGER); CREATE TABLE t2 (b INTEGER); ...]"),
              std::string::npos)
        << message;
  }
}

TEST(ColmapDatabase, ACreationThatFailsNamesTheDatabaseAndLeavesNoTemporary) {
  TempDir dir;
  const std::string path = dir.File("missing_folder/new.db");
  try {
    ColmapDatabase db(path, ColmapDatabase::Mode::kCreateIfMissing);
    FAIL() << "expected an error";
  } catch (const DatabaseError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("cannot open database " + path + ": ", 0), 0u) << message;
    EXPECT_EQ(message.find(".tmp-"), std::string::npos) << message;
  }
  // A stale temporary of a killed creation and its journal are removed by the next one, also
  // when the database exists (a creator killed after its link leaves a second name behind).
  const std::string made = dir.File("made.db");
  const pid_t gone = fork();
  if (gone == 0) _exit(0);
  waitpid(gone, nullptr, 0);
  const std::string stale = made + ".tmp-" + std::to_string(gone);
  for (int round = 0; round < 2; ++round) {
    std::ofstream(stale) << "half";
    std::ofstream(stale + "-journal") << "half";
    ColmapDatabase db(made, ColmapDatabase::Mode::kCreateIfMissing);
    EXPECT_EQ(db.created(), round == 0);  // Created once, then opened.
    EXPECT_FALSE(std::filesystem::exists(stale)) << round;
    EXPECT_FALSE(std::filesystem::exists(stale + "-journal")) << round;
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
  }
  EXPECT_FALSE(ColmapDatabase(made, ColmapDatabase::Mode::kOpenExisting).created());
}

TEST(ColmapDatabase, TransactionRollsBackWhenNotCommitted) {
  Fixture f;
  {
    SqliteTransaction txn(f.db.connection());
    f.db.WriteKeypoints(f.a, {{1, 1}});
  }
  EXPECT_FALSE(f.db.ExistsKeypoints(f.a));
}

}  // namespace
}  // namespace cgmatch
