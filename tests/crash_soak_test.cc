// Crash-and-resume soak: each long command is killed (SIGKILL to its process group) at
// random moments across its run, then rerun with --resume (export-hloc: rerun) until it
// finishes; the final output must equal an uninterrupted run's, and a database must pass
// SQLite's integrity check after every kill. Small inputs keep it inside a minute; the
// kill moments are drawn from a seeded generator (CGMATCH_SOAK_SEED), the timing of the
// machine does the rest; CGMATCH_SOAK_KILLS_FACTOR multiplies the number of kills.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/pairs.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "localization/synthetic/synthetic_scene.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::CanonicalDump;
using testing::Cgmatch;
using testing::RunCommand;
using testing::TempDir;

uint32_t SoakSeed() {
  const char* env = std::getenv("CGMATCH_SOAK_SEED");
  return env ? static_cast<uint32_t>(std::strtoul(env, nullptr, 10)) : 18u;
}

double Seconds(const std::function<void()>& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Starts `command` in its own process group, kills the group after `delay_s`; returns
// whether it was still running (a kill that came after the end tests nothing new).
bool RunAndKill(const std::string& command, double delay_s) {
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    execl("/bin/sh", "sh", "-c", (command + " >/dev/null 2>&1").c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  setpgid(pid, pid);
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  const bool running = waitpid(pid, nullptr, WNOHANG) == 0;
  kill(-pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return running;
}

struct SoakCounts {
  int kills = 0;
  int killed_while_running = 0;
};

// Kills `command` `num_kills` times at moments uniform in [0, 1.1 x its run time], each
// followed by `check_after_kill` and then `resume` (which must succeed at once) and
// `check_final`.
SoakCounts Soak(const std::string& name, const std::string& command, const std::string& resume, double full_run_s,
                int num_kills, const std::function<void()>& reset, const std::function<void()>& check_after_kill,
                const std::function<void()>& check_final) {
  // CGMATCH_SOAK_KILLS_FACTOR=N: N times as many kills (the longer run docs/reliability.md reports).
  if (const char* factor = std::getenv("CGMATCH_SOAK_KILLS_FACTOR")) num_kills *= std::max(1, std::atoi(factor));
  std::mt19937 rng(SoakSeed());
  std::uniform_real_distribution<double> moment(0.0, 1.1 * full_run_s);
  SoakCounts counts;
  for (int k = 0; k < num_kills; ++k) {
    SCOPED_TRACE(name + " kill " + std::to_string(k));
    reset();
    const double delay = moment(rng);
    counts.killed_while_running += RunAndKill(command, delay) ? 1 : 0;
    ++counts.kills;
    check_after_kill();
    const auto r = RunCommand(resume);
    EXPECT_EQ(r.exit_code, 0) << "after a kill at " << delay << " s:\n" << r.output;
    check_final();
    if (::testing::Test::HasFailure()) break;
  }
  // A soak whose kills all came after the end tested nothing: most must land mid-run (the
  // moments are uniform over 1.1 x the run, so about 9 in 10 do).
  EXPECT_GE(2 * counts.killed_while_running, counts.kills) << name << ": too few kills landed while the command ran";
  std::printf("soak %s: %d kills (%d while running, full run %.2f s), %s\n", name.c_str(), counts.kills,
              counts.killed_while_running, full_run_s,
              ::testing::Test::HasFailure() ? "FAILED" : "each resumed to the uninterrupted result");
  return counts;
}

void ExpectIntact(const std::string& db) {
  if (fs::exists(db)) {
    EXPECT_EQ(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting).connection().IntegrityCheck(), "ok");
  }
}

std::string Dump(const std::string& db) { return CanonicalDump(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting)); }

void RemoveDatabase(const std::string& db) {
  for (const char* suffix : {"", "-journal", "-wal", "-shm"}) fs::remove(db + suffix);
}

TEST(CrashSoak, ImportMatches) {
  TempDir dir;
  ASSERT_EQ(RunCommand(Cgmatch("example --output_path " + dir.File("ex") + " --num_images 12 --num_points 6000")).exit_code, 0);
  const std::string args = " --image_path " + dir.File("ex/images") + " --matches_path " + dir.File("ex/matches.txt");
  std::string expected;
  const double full = Seconds([&] {
    ASSERT_EQ(RunCommand(Cgmatch("import-matches --database_path " + dir.File("full.db") + args)).exit_code, 0);
  });
  expected = Dump(dir.File("full.db"));
  const std::string db = dir.File("victim.db");
  const auto counts = Soak(
      "import-matches", Cgmatch("import-matches --database_path " + db + args),
      Cgmatch("import-matches --database_path " + db + args + " --resume"), full, 8, [&] { RemoveDatabase(db); },
      [&] { ExpectIntact(db); }, [&] { EXPECT_SAME_DUMP(Dump(db), expected); });
  EXPECT_GT(counts.killed_while_running, 0);
}

TEST(CrashSoak, MatchWithTheNetwork) {
  TempDir dir;
  ASSERT_EQ(RunCommand(Cgmatch("example --output_path " + dir.File("ex") + " --num_images 5")).exit_code, 0);
  const std::string args = " --image_path " + dir.File("ex/images") + " --pairs " + dir.File("ex/pairs.txt") +
                           " --config cgmatch_tiny --match_threshold 0";
  const double full = Seconds(
      [&] { ASSERT_EQ(RunCommand(Cgmatch("match --database_path " + dir.File("full.db") + args)).exit_code, 0); });
  const std::string expected = Dump(dir.File("full.db"));
  const std::string db = dir.File("victim.db");
  const auto counts = Soak(
      "match", Cgmatch("match --database_path " + db + args), Cgmatch("match --database_path " + db + args + " --resume"),
      full, 4, [&] { RemoveDatabase(db); }, [&] { ExpectIntact(db); }, [&] { EXPECT_SAME_DUMP(Dump(db), expected); });
  EXPECT_GT(counts.killed_while_running, 0);
}

TEST(CrashSoak, Localize) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempDir dir;
  const std::string gt = shared_dir + "/colmap_gt_model", split = dir.File("split"), db = dir.File("db.db");
  auto run = [&](const std::string& args) {
    const auto r = RunCommand(Cgmatch(args));
    ASSERT_EQ(r.exit_code, 0) << args << "\n" << r.output;
  };
  run("split-model --model_path " + gt +
      " --query_names templeSR0002.png,templeSR0004.png,templeSR0007.png,templeSR0009.png,templeSR0011.png,"
      "templeSR0014.png --output_path " + split);
  run("database create --database_path " + db + " --reference_path " + split + "/reference");
  run("pairs sequential --database_path " + db + " --window 3 --output_path " + dir.File("pairs.txt"));
  SyntheticMatchOptions options;
  options.num_points = 4000;
  options.noise_px = 0.5;
  options.outlier_ratio = 0.2;
  options.seed = 1;
  WriteRawMatchesText(dir.File("m.txt"), SynthesizeMatches(gt, ReadPairsFile(dir.File("pairs.txt"), {}), options));
  WriteRawMatchesText(dir.File("loc.txt"), SynthesizeMatches(gt, ReadPairsFile(split + "/pairs_loc.txt", {}), options));
  run("import-matches --database_path " + db + " --matches_path " + dir.File("m.txt"));
  run("verify --database_path " + db + " --reference_path " + split + "/reference");
  run("triangulate --database_path " + db + " --reference_path " + split + "/reference --output_path " + dir.File("map"));
  const std::string base = "localize --reference_path " + dir.File("map") + " --queries " + split +
                           "/queries_with_intrinsics.txt --pairs " + split + "/pairs_loc.txt --matches_path " +
                           dir.File("loc.txt") + " --output_path ";
  const double full = Seconds([&] { run(base + dir.File("full_poses.txt")); });
  const std::string expected = testing::ReadFileBytes(dir.File("full_poses.txt"));
  ASSERT_FALSE(expected.empty());
  const std::string poses = dir.File("poses.txt");
  Soak(
      "localize", Cgmatch(base + poses), Cgmatch(base + poses + " --resume"), full, 4,
      [&] {
        fs::remove(poses);
        fs::remove(poses + "_log.csv");
      },
      [] {}, [&] { EXPECT_EQ(testing::ReadFileBytes(poses), expected); });
}

std::string HlocDump(const std::string& folder, const std::vector<std::string>& names) {
  std::ostringstream s;
  HlocFeaturesFile features(folder + "/features.h5", HlocFeaturesFile::Mode::kRead);
  HlocMatchesFile matches(folder + "/matches.h5", HlocMatchesFile::Mode::kRead);
  for (const auto& n : names) {
    const auto f = features.Read(n);
    s << n << " " << f.keypoints.size() << " " << (f.keypoints.empty() ? 0.f : f.keypoints.back().x) << "\n";
    for (const auto& m : names) {
      std::vector<float> scores;
      if (const auto p = matches.ReadPairs(n, m, &scores)) s << n << "-" << m << " " << p->size() << "\n";
    }
  }
  return s.str();
}

TEST(CrashSoak, ExportHloc) {
  TempDir dir;
  const std::string db = testing::ImportedExample(dir.path().string(), 12, 6000);
  ASSERT_FALSE(::testing::Test::HasFailure());
  std::vector<std::string> names;
  for (const auto& image : ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting).ReadImages()) names.push_back(image.name);
  const double full = Seconds([&] {
    ASSERT_EQ(RunCommand(Cgmatch("export-hloc --database_path " + db + " --output_path " + dir.File("full"))).exit_code, 0);
  });
  const std::string expected = HlocDump(dir.File("full"), names);
  const std::string command = Cgmatch("export-hloc --database_path " + db + " --output_path " + dir.File("out"));
  Soak(
      "export-hloc", command, command, full, 4, [&] { fs::remove_all(dir.File("out")); },
      [&] {
        // Killed: no files yet, or complete ones (matches.h5 is renamed last), never a
        // half file under the final names.
        if (fs::exists(dir.File("out/matches.h5"))) {
          EXPECT_EQ(HlocDump(dir.File("out"), names), expected);
        }
      },
      [&] {
        EXPECT_EQ(HlocDump(dir.File("out"), names), expected);
        for (const auto& entry : fs::directory_iterator(dir.File("out"))) {
          EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
        }
      });
}

}  // namespace
}  // namespace cgmatch
