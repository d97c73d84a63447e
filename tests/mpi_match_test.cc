// `mpirun -np N cgmatch match` (plugin/mpi_match.h) through Debian's Open MPI and the real
// binary: the ranks' database is the one a single `cgmatch match` writes, bit for bit (ids,
// keypoints, matches, scores), for N = 1, 2, 3; after a rank or the whole job is killed, a
// rerun with --resume (on any number of ranks) gives it again; bad images and failing pairs
// are reported and skipped as in one process.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>

#include "db_io/colmap_database.h"
#include "db_io/sqlite_handle.h"
#include "db_io/testing.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::Cgmatch;
using testing::ExactDump;
using testing::RunCommand;
using testing::TempDir;

// Three ranks on a 2-core machine, as root in CI containers (where shared memory's single-copy
// transfer is often not permitted), and a hung job is a failure, not a hung suite.
std::string OnRanks(int n, const std::string& command) {
  return "OMPI_MCA_btl_vader_single_copy_mechanism=none timeout 300 " + std::string(CGMATCH_MPIEXEC) +
         " --oversubscribe --allow-run-as-root -np " + std::to_string(n) + " " + command;
}

bool JobComplete(const std::string& path) {
  const ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
  SqliteStatement stmt(db.connection(), "SELECT complete FROM cgmatch_job WHERE id = 1;");
  return stmt.Step() && stmt.ColumnInt64(0) != 0;
}

// The crash tests' binary on `n` ranks, rank `rank` SIGKILLing itself after `pairs` progress calls.
std::string KilledOnRanks(int n, int rank, int pairs, const std::string& args) {
  return "CGMATCH_TEST_KILL_RANK=" + std::to_string(rank) + " CGMATCH_TEST_KILL_AFTER_PAIRS=" + std::to_string(pairs) +
         " " + OnRanks(n, std::string(CGMATCH_KILLABLE_BIN) + " " + args);
}

std::string DumpOf(const std::string& path) { return ExactDump(ColmapDatabase(path, ColmapDatabase::Mode::kOpenExisting)); }

struct MpiExample {
  TempDir dir;
  std::string root, args;
  MpiExample() {
    root = dir.File("example");
    EXPECT_EQ(RunCommand(Cgmatch("example --output_path " + root + " --num_images 5")).exit_code, 0);
    args = " --image_path " + root + "/images --pairs " + root +
           "/pairs.txt --config cgmatch_tiny --match_threshold 0 --num_threads 1";
  }
  std::string SingleProcessDump(const std::string& extra = "") {
    const std::string db = dir.File("single.db");
    const auto r = RunCommand(Cgmatch("match --database_path " + db + args + extra));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return DumpOf(db);
  }
};

TEST(MpiMatch, OneTwoAndThreeRanksWriteTheDatabaseOfOneProcess) {
  MpiExample ex;
  const std::string single = ex.SingleProcessDump();
  ASSERT_NE(single.find("pair "), std::string::npos);
  for (int n = 1; n <= 3; ++n) {
    SCOPED_TRACE(std::to_string(n) + " ranks");
    const std::string db = ex.dir.File("ranks" + std::to_string(n) + ".db");
    const auto r = RunCommand(OnRanks(n, Cgmatch("match --database_path " + db + ex.args)));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_SAME_DUMP(DumpOf(db), single);
    EXPECT_EQ(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting).CountRows("cgmatch_staged_matches"), 0u);
    // One rank is a plain process; with more, rank 0 matched its share of the 9 pairs only.
    if (n == 3) {
      EXPECT_NE(r.output.find("ranks: 3 (rank 0 matched 3 pairs)"), std::string::npos) << r.output;
    }
  }
  // A finished job again: with --resume there is nothing to match (every rank agrees); without,
  // rank 0 refuses before matching begins and the others stop quietly (one line, no hang).
  const std::string db = ex.dir.File("ranks3.db");
  auto again = RunCommand(OnRanks(3, Cgmatch("match --database_path " + db + ex.args + " --resume")));
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("(9 resumed"), std::string::npos) << again.output;
  again = RunCommand(OnRanks(3, Cgmatch("match --database_path " + db + ex.args)));
  EXPECT_NE(again.exit_code, 0);
  const std::string refused = "already has keypoints";
  ASSERT_NE(again.output.find(refused), std::string::npos) << again.output;
  EXPECT_EQ(again.output.find(refused, again.output.find(refused) + 1), std::string::npos) << again.output;
  EXPECT_SAME_DUMP(DumpOf(db), single);
  // --shard is the way without MPI; under mpirun it is refused once, by rank 0.
  const auto shard = RunCommand(OnRanks(2, Cgmatch("match --shard 1/2 --output " + ex.dir.File("s.txt") + ex.args)));
  EXPECT_NE(shard.exit_code, 0);
  const std::string refusal = "--shard splits a job over machines without MPI";
  ASSERT_NE(shard.output.find(refusal), std::string::npos) << shard.output;
  EXPECT_EQ(shard.output.find(refusal, shard.output.find(refusal) + 1), std::string::npos) << shard.output;
}

TEST(MpiMatch, AKilledRankOrAKilledJobResumesToTheSameDatabase) {
  MpiExample ex;
  const std::string single = ex.SingleProcessDump();
  // A worker rank SIGKILLed after its first pair: mpirun ends the job.
  const std::string worker = ex.dir.File("worker.db");
  auto r = RunCommand(KilledOnRanks(3, 2, 1, "match --database_path " + worker + ex.args));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_FALSE(JobComplete(worker));  // Rank 2 had its pairs: rank 0 had started the job.
  r = RunCommand(OnRanks(3, Cgmatch("match --database_path " + worker + ex.args + " --resume")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_SAME_DUMP(DumpOf(worker), single);
  // Rank 0, the writer, SIGKILLed after staging 4 pairs; resumed on two ranks, then on one.
  const std::string writer = ex.dir.File("writer.db");
  r = RunCommand(KilledOnRanks(3, 0, 4, "match --database_path " + writer + ex.args));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_EQ(ColmapDatabase(writer, ColmapDatabase::Mode::kOpenExisting).CountRows("cgmatch_pair_state"), 4u);
  r = RunCommand(KilledOnRanks(2, 1, 1, "match --database_path " + writer + ex.args + " --resume"));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_FALSE(JobComplete(writer));
  r = RunCommand(OnRanks(1, Cgmatch("match --database_path " + writer + ex.args + " --resume")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(JobComplete(writer));
  EXPECT_SAME_DUMP(DumpOf(writer), single);
}

// An undecodable image named by a pair (rank 0 reads the images: --skip_bad_images) and an
// image that breaks after the database was made (a worker's network fails on its pairs:
// --skip_failed_pairs), on ranks and in one process.
TEST(MpiMatch, BadImagesAndFailingPairsAreReportedAndSkippedAsInOneProcess) {
  MpiExample ex;
  const std::string images = ex.dir.File("images");
  fs::copy(ex.root + "/images", images);
  std::ofstream(images + "/zz_bad.png") << "not an image";
  {
    std::ifstream in(ex.root + "/pairs.txt");
    std::ofstream out(ex.dir.File("pairs.txt"));
    out << in.rdbuf() << "view_00.png zz_bad.png\n";
  }
  const std::string args = " --image_path " + images + " --pairs " + ex.dir.File("pairs.txt") +
                           " --config cgmatch_tiny --match_threshold 0 --num_threads 1 --skip_bad_images";
  const std::string single = ex.dir.File("single.db"), ranks = ex.dir.File("ranks.db");
  for (const std::string& db : {single, ranks}) {
    const auto r = RunCommand(Cgmatch("database create --database_path " + db + " --image_path " + images +
                                      " --skip_bad_images"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  std::ofstream(images + "/view_03.png", std::ios::trunc) << "broken since";
  // Without --skip_failed_pairs the job stops on the first failing pair, naming the image.
  auto r = RunCommand(OnRanks(3, Cgmatch("match --database_path " + ranks + args)));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("view_03.png: cannot decode image"), std::string::npos) << r.output;
  r = RunCommand(Cgmatch("match --database_path " + single + args + " --skip_failed_pairs"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped image " + images + "/zz_bad.png"), std::string::npos) << r.output;
  r = RunCommand(OnRanks(3, Cgmatch("match --database_path " + ranks + args + " --skip_failed_pairs --resume")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("skipping pair: " + images + "/view_03.png: cannot decode image"), std::string::npos)
      << r.output;
  const ColmapDatabase a(single, ColmapDatabase::Mode::kOpenExisting), b(ranks, ColmapDatabase::Mode::kOpenExisting);
  EXPECT_EQ(b.CountRows("cgmatch_pair_state"), 9u);
  EXPECT_SAME_DUMP(ExactDump(b), ExactDump(a));
}

}  // namespace
}  // namespace cgmatch
