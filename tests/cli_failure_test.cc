// Bad input through the real `cgmatch` binary: one clear error line, a non-zero exit, and
// a database that is never half-written; kill -9 during an import followed by --resume.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "db_io/colmap_database.h"
#include "db_io/testing.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

using testing::CanonicalDump;
using testing::Cgmatch;
using testing::CgmatchKilledAfter;
using testing::RunCommand;
using testing::TempDir;

// A generated example (images, GT model, pairs, raw matches) per test.
struct Example {
  TempDir dir;
  std::string root, images, db;
  explicit Example(int num_images = 8, int num_points = 3000) {
    root = dir.File("example");
    images = root + "/images";
    db = dir.File("database.db");
    const auto r = RunCommand(Cgmatch("example --output_path " + root + " --num_images " + std::to_string(num_images) +
                               " --num_points " + std::to_string(num_points)));
    EXPECT_EQ(r.exit_code, 0) << r.output;
  }
  testing::CommandResult Import(const std::string& extra = "") const {
    return RunCommand(Cgmatch("import-matches --database_path " + db + " --image_path " + images + " --matches_path " + root +
                       "/matches.txt " + extra));
  }
};

std::string LastLine(const std::string& output) {
  auto end = output.find_last_not_of('\n');
  if (end == std::string::npos) return "";
  const auto start = output.rfind('\n', end);
  return output.substr(start == std::string::npos ? 0 : start + 1, end - (start == std::string::npos ? 0 : start + 1) + 1);
}

TEST(CliFailure, HelpWorksEverywhere) {
  for (const char* cmd : {"--help", "database --help", "database create --help", "pairs sequential --help",
                          "import-matches --help", "export-hloc --help", "version"}) {
    const auto r = RunCommand(Cgmatch(cmd));
    EXPECT_EQ(r.exit_code, 0) << cmd << "\n" << r.output;
  }
  EXPECT_NE(RunCommand(Cgmatch("no-such-command")).exit_code, 0);
}

TEST(CliFailure, GarbageOrTruncatedPairsFileNamesTheLine) {
  Example ex;
  std::ofstream(ex.dir.File("garbage.txt")) << "view_00.png view_01.png\n\x01\x02 binary \x03\x04 stuff here\n";
  auto r = ex.Import("--pairs " + ex.dir.File("garbage.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(LastLine(r.output).find("garbage.txt:2: expected two image names, found 5 fields"), std::string::npos)
      << r.output;
  std::ofstream(ex.dir.File("truncated.txt")) << "view_00.png view_01.png\nview_01.pn";
  r = ex.Import("--pairs " + ex.dir.File("truncated.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("truncated.txt:2: expected two image names, found 1 fields"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(ex.db) &&
               ColmapDatabase(ex.db, ColmapDatabase::Mode::kOpenExisting).CountRows("keypoints") > 0);
}

TEST(CliFailure, UnknownImageNamesAreReportedWithTheLine) {
  Example ex;
  std::ofstream(ex.dir.File("pairs.txt")) << "# comment\nview_00.png view_01.png\nview_00.png ghost.png\n";
  const auto r = ex.Import("--pairs " + ex.dir.File("pairs.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("pairs.txt:3: unknown image 'ghost.png'"), std::string::npos) << r.output;
}

TEST(CliFailure, MissingOrCorruptImagesStopOrAreSkipped) {
  Example ex;
  std::filesystem::remove(ex.images + "/view_03.png");
  std::ofstream(ex.images + "/view_04.png") << "corrupt";
  std::ofstream(ex.root + "/pairs_all.txt") << "view_00.png view_01.png\nview_02.png view_04.png\n";
  auto r = ex.Import("--pairs " + ex.root + "/pairs_all.txt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("view_04.png: cannot decode image"), std::string::npos) << r.output;
  // The image transaction was rolled back, and the database this failed first run created
  // is not left behind empty.
  EXPECT_FALSE(std::filesystem::exists(ex.db));
  r = ex.Import("--pairs " + ex.root + "/pairs_all.txt --skip_bad_images");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped image"), std::string::npos);
  ColmapDatabase db(ex.db, ColmapDatabase::Mode::kOpenExisting);
  EXPECT_EQ(db.CountRows("matches"), 1u);
  // The matches file names view_03 (now missing): without --pairs it is reported.
  r = RunCommand(Cgmatch("import-matches --database_path " + ex.dir.File("other.db") + " --image_path " + ex.images +
                  " --matches_path " + ex.root + "/matches.txt"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("image 'view_03.png' is neither in"), std::string::npos) << r.output;
}

TEST(CliFailure, LockedDatabaseIsAClearErrorAndUnchanged) {
  Example ex;
  ASSERT_EQ(RunCommand(Cgmatch("database create --database_path " + ex.db + " --image_path " + ex.images)).exit_code, 0);
  const std::string before = CanonicalDump(ColmapDatabase(ex.db, ColmapDatabase::Mode::kOpenExisting));
  {
    SqliteConnection holder(ex.db, false);
    holder.Execute("BEGIN EXCLUSIVE;");
    const auto r = ex.Import();
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("database is locked by another process"), std::string::npos) << r.output;
    holder.Execute("ROLLBACK;");
  }
  EXPECT_SAME_DUMP(CanonicalDump(ColmapDatabase(ex.db, ColmapDatabase::Mode::kOpenExisting)), before);
}

TEST(CliFailure, KilledImportResumesToTheUninterruptedResult) {
  Example ex;
  ASSERT_EQ(ex.Import().exit_code, 0);
  const std::string expected = CanonicalDump(ColmapDatabase(ex.db, ColmapDatabase::Mode::kOpenExisting));
  for (int kill_after : {2, 7}) {
    const std::string db = ex.dir.File("killed" + std::to_string(kill_after) + ".db");
    const std::string base = "import-matches --database_path " + db + " --image_path " + ex.images +
                             " --matches_path " + ex.root + "/matches.txt";
    auto r = RunCommand(CgmatchKilledAfter(kill_after, base));
    EXPECT_EQ(r.exit_code, 128 + SIGKILL) << r.output;
    {
      ColmapDatabase killed(db, ColmapDatabase::Mode::kOpenExisting);
      EXPECT_EQ(killed.connection().IntegrityCheck(), "ok");
    }
    r = RunCommand(Cgmatch(base));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.output.find("rerun with --resume"), std::string::npos) << r.output;
    r = RunCommand(Cgmatch(base + " --resume"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("(" + std::to_string(kill_after) + " resumed"), std::string::npos) << r.output;
    EXPECT_SAME_DUMP(CanonicalDump(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting)), expected);
  }
}

// A kill from outside at an arbitrary moment: whatever was committed, --resume completes it.
TEST(CliFailure, ExternalKillNineThenResume) {
  Example ex(12, 6000);
  ASSERT_EQ(ex.Import().exit_code, 0);
  const std::string expected = CanonicalDump(ColmapDatabase(ex.db, ColmapDatabase::Mode::kOpenExisting));
  const std::string db = ex.dir.File("victim.db");
  const std::string args = "import-matches --database_path " + db + " --image_path " + ex.images + " --matches_path " +
                           ex.root + "/matches.txt";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // `exec`: the shell becomes cgmatch, so the pid is the process to kill (no pattern kill).
    execl("/bin/sh", "sh", "-c", ("exec " + Cgmatch(args) + " >/dev/null 2>&1").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // The moment: the new database has appeared (with its whole schema, linked into place), so
  // the job has started; polled, bounded, not slept on.
  bool started = false;
  for (int i = 0; i < 3000 && !started; ++i) {
    started = std::filesystem::exists(db);
    if (!started && waitpid(pid, nullptr, WNOHANG) == pid) break;  // Ended without a database.
    if (!started) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const bool running = started && waitpid(pid, nullptr, WNOHANG) == 0;
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  ASSERT_TRUE(started) << "the import never created " << db;
  ASSERT_TRUE(running) << "the import had finished before the kill";
  EXPECT_EQ(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting).connection().IntegrityCheck(), "ok");
  // --resume also starts a job killed before it was registered.
  const auto r = RunCommand(Cgmatch(args + " --resume"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_SAME_DUMP(CanonicalDump(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting)), expected);
}

}  // namespace
}  // namespace cgmatch
