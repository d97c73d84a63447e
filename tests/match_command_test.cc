// `cgmatch match` end to end with the network (random weights: the geometry is
// meaningless, the plumbing is not): images -> network -> quantizer -> database that
// Debian's colmap reads; a killed run resumes to the uninterrupted result.
#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "db_io/colmap_database.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

using testing::CanonicalDump;
using testing::Cgmatch;
using testing::CgmatchKilledAfter;
using testing::RunCommand;
using testing::TempDir;

struct MatchExample {
  TempDir dir;
  std::string root, args;
  MatchExample() {
    root = dir.File("example");
    EXPECT_EQ(RunCommand(Cgmatch("example --output_path " + root + " --num_images 5")).exit_code, 0);
    args = " --image_path " + root + "/images --pairs " + root + "/pairs.txt --config cgmatch_tiny --match_threshold 0";
  }
};

TEST(MatchCommand, NetworkMatchesReachAColmapReadableDatabase) {
  CGMATCH_REQUIRE_COLMAP();
  MatchExample ex;
  const std::string db = ex.dir.File("db.db");
  const auto r = RunCommand(Cgmatch("match --database_path " + db + ex.args));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("backbone runs: 5 for 5 images"), std::string::npos) << r.output;
  {
    ColmapDatabase database(db, ColmapDatabase::Mode::kOpenExisting);
    EXPECT_EQ(database.ReadImages().size(), 5u);
    EXPECT_EQ(database.ReadMatchedPairs().size(), 9u);  // Sequential window 3 over 5 images.
    for (const auto& image : database.ReadImages()) EXPECT_GT(database.NumKeypoints(image.image_id), 0u);
  }
  const auto verify = RunCommand("colmap matches_importer --database_path " + db + " --match_list_path " + ex.root +
                                 "/pairs.txt --match_type pairs --SiftMatching.use_gpu 0");
  EXPECT_EQ(verify.exit_code, 0) << verify.output;
}

TEST(MatchCommand, KilledRunResumes) {
  MatchExample ex;
  const std::string full = ex.dir.File("full.db"), killed = ex.dir.File("killed.db");
  ASSERT_EQ(RunCommand(Cgmatch("match --database_path " + full + ex.args)).exit_code, 0);
  auto r = RunCommand(CgmatchKilledAfter(4, "match --database_path " + killed + ex.args));
  EXPECT_EQ(r.exit_code, 128 + SIGKILL) << r.output;
  r = RunCommand(Cgmatch("match --database_path " + killed + ex.args + " --resume"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(4 resumed"), std::string::npos) << r.output;
  EXPECT_SAME_DUMP(CanonicalDump(ColmapDatabase(killed, ColmapDatabase::Mode::kOpenExisting)),
                   CanonicalDump(ColmapDatabase(full, ColmapDatabase::Mode::kOpenExisting)));
}

// The co-visibility pre-pass (`--keep_top_k 2`: 9 pairs scored, each image's 2 best matched)
// killed while scoring and while matching resumes to the uninterrupted database, with every
// score kept; the pairs file of `pairs prune` with the same selection makes the same database;
// a shard refuses the pre-pass.
TEST(MatchCommand, CovisibilityPrePassResumesAndEqualsPairsPrune) {
  MatchExample ex;
  const std::string prune = " --keep_top_k 2";
  const std::string full = ex.dir.File("full.db");
  auto r = RunCommand(Cgmatch("match --database_path " + full + ex.args + prune));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto dump = [](const std::string& db) { return CanonicalDump(ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting)); };
  const auto num_pairs = [](const std::string& db) {
    return ColmapDatabase(db, ColmapDatabase::Mode::kOpenExisting).ReadMatchedPairs().size();
  };
  ASSERT_GT(num_pairs(full), 0u);
  ASSERT_LT(num_pairs(full), 9u);
  EXPECT_EQ(ColmapDatabase(full, ColmapDatabase::Mode::kOpenExisting).CountRows("cgmatch_covisibility"), 9u);
  for (int kill_after : {5, 12}) {  // 9 scoring calls, then the matching ones.
    const std::string killed = ex.dir.File("killed" + std::to_string(kill_after) + ".db");
    r = RunCommand(CgmatchKilledAfter(kill_after, "match --database_path " + killed + ex.args + prune));
    EXPECT_EQ(r.exit_code, 128 + SIGKILL) << r.output;
    r = RunCommand(Cgmatch("match --database_path " + killed + ex.args + prune + " --resume"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_SAME_DUMP(dump(killed), dump(full));
    EXPECT_EQ(ColmapDatabase(killed, ColmapDatabase::Mode::kOpenExisting).CountRows("cgmatch_covisibility"), 9u);
  }
  const std::string kept = ex.dir.File("kept.txt"), from_file = ex.dir.File("from_file.db");
  r = RunCommand(Cgmatch("pairs prune --image_path " + ex.root + "/images --pairs " + ex.root +
                         "/pairs.txt --config cgmatch_tiny --output_path " + kept + prune));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cgmatch("match --database_path " + from_file + " --image_path " + ex.root + "/images --pairs " + kept +
                         " --config cgmatch_tiny --match_threshold 0"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_SAME_DUMP(dump(from_file), dump(full));
  r = RunCommand(Cgmatch("match --shard 1/2 --output " + ex.dir.File("shard.txt") + ex.args + prune));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(ex.dir.File("shard.txt")));
}

// A job split over three machines (`match --shard K/3`, contiguous runs of the job's order) and
// merged (`database merge-shards`) is the database of one `match`: the same images with the
// same ids, keypoints, matches and cgmatch's side tables.
TEST(MatchCommand, ShardsMergeIntoTheDatabaseOfOneRun) {
  MatchExample ex;
  const std::string full = ex.dir.File("full.db"), merged = ex.dir.File("merged.db");
  ASSERT_EQ(RunCommand(Cgmatch("match --database_path " + full + ex.args)).exit_code, 0);
  std::string shards;
  size_t pairs_in_shards = 0;
  for (int k = 1; k <= 3; ++k) {
    const std::string out = ex.dir.File("shard" + std::to_string(k) + ".txt");
    const auto r = RunCommand(Cgmatch("match --shard " + std::to_string(k) + "/3 --output " + out + ex.args));
    ASSERT_EQ(r.exit_code, 0) << r.output;
    pairs_in_shards += ReadRawMatchesText(out).size();
    shards += " " + out;
  }
  EXPECT_EQ(pairs_in_shards, 9u);  // Sequential window 3 over 5 images.
  const auto r = RunCommand(Cgmatch("database merge-shards --database_path " + merged + " --image_path " + ex.root +
                                    "/images --pairs " + ex.root + "/pairs.txt --shards" + shards));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const ColmapDatabase a(full, ColmapDatabase::Mode::kOpenExisting), b(merged, ColmapDatabase::Mode::kOpenExisting);
  ASSERT_EQ(b.ReadImages().size(), 5u);
  EXPECT_SAME_DUMP(testing::ExactDump(b), testing::ExactDump(a));
  // A shard given twice, a shard number out of range, and --shard without --output are refused.
  const auto twice = RunCommand(Cgmatch("database merge-shards --database_path " + ex.dir.File("x.db") + " --image_path " +
                                        ex.root + "/images --pairs " + ex.root + "/pairs.txt --shards" + shards + " " +
                                        ex.dir.File("shard1.txt")));
  EXPECT_EQ(twice.exit_code, 1);
  EXPECT_NE(twice.output.find("is in both"), std::string::npos) << twice.output;
  EXPECT_FALSE(std::filesystem::exists(ex.dir.File("x.db")));
  const auto range = RunCommand(Cgmatch("match --shard 4/3 --output " + ex.dir.File("s.txt") + ex.args));
  EXPECT_EQ(range.exit_code, 1);
  EXPECT_NE(range.output.find("K/N needs 1 <= K <= N"), std::string::npos) << range.output;
  const auto no_output = RunCommand(Cgmatch("match --shard 1/3" + ex.args));
  EXPECT_EQ(no_output.exit_code, 1);
  EXPECT_NE(no_output.output.find("--shard writes raw matches to --output"), std::string::npos) << no_output.output;
  // What only the database step does is refused with --shard; a missing shard is refused by the merge.
  const auto job_flag = RunCommand(Cgmatch("match --shard 1/3 --output " + ex.dir.File("s.txt") + " --quantization centroid" + ex.args));
  EXPECT_EQ(job_flag.exit_code, 1);
  EXPECT_NE(job_flag.output.find("--quantization applies to the database, not to --shard"), std::string::npos)
      << job_flag.output;
  const auto stray = RunCommand(Cgmatch("match --database_path " + ex.dir.File("y.db") + " --output " + ex.dir.File("s.txt") + ex.args));
  EXPECT_EQ(stray.exit_code, 1);
  EXPECT_NE(stray.output.find("--output is the raw matches file of --shard"), std::string::npos) << stray.output;
  const auto missing = RunCommand(Cgmatch("database merge-shards --database_path " + ex.dir.File("z.db") + " --image_path " +
                                          ex.root + "/images --pairs " + ex.root + "/pairs.txt --shards " +
                                          ex.dir.File("shard1.txt") + " " + ex.dir.File("shard2.txt")));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("3 pairs of " + ex.root + "/pairs.txt are in no shard"), std::string::npos) << missing.output;
  EXPECT_FALSE(std::filesystem::exists(ex.dir.File("z.db")));
}

// The matcher flags that set enums and process-wide state through callbacks: each choice
// changes the points written (the shipped file's default is the quadratic fit + patch refinement).
TEST(MatchCommand, SubpixelRefinementAndThreadFlagsTakeEffect) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  TempDir dir;
  const std::string pair = " " + shared_dir + "/img1.png " + shared_dir + "/img2.png";
  auto run = [&](const std::string& name, const std::string& flags) {
    const std::string out = dir.File(name + ".txt");
    const auto r = RunCommand(Cgmatch("match-pair" + pair + " --output " + out + flags));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return ReadRawMatchesText(out).at(0).matches;
  };
  const auto shipped = run("shipped", " --num_threads 1");
  const auto unrefined = run("unrefined", " --refinement none");
  const auto expectation = run("expectation", " --refinement none --subpixel expectation --num_threads 2");
  ASSERT_GT(shipped.size(), 100u);
  ASSERT_EQ(shipped.size(), unrefined.size());
  ASSERT_EQ(unrefined.size(), expectation.size());
  size_t refined = 0, refit = 0;
  for (size_t i = 0; i < shipped.size(); ++i) {
    EXPECT_EQ(shipped[i].x0, unrefined[i].x0);  // The first points stay.
    refined += shipped[i].x1 != unrefined[i].x1;
    refit += unrefined[i].x1 != expectation[i].x1;
  }
  EXPECT_GT(refined, shipped.size() / 2);
  EXPECT_GT(refit, shipped.size() / 2);
  for (const char* bad : {" --subpixel cubic", " --refinement lk", " --num_threads -1"}) {
    const auto r = RunCommand(Cgmatch("match-pair" + pair + " --output " + dir.File("bad.txt") + bad));
    EXPECT_EQ(r.exit_code, 1) << bad;
  }
}

TEST(MatchCommand, MatchPairWritesTheTextFormatAndAVisualization) {
  MatchExample ex;
  const std::string out = ex.dir.File("m.txt"), png = ex.dir.File("m.png");
  const auto r = RunCommand(Cgmatch("match-pair " + ex.root + "/images/view_00.png " + ex.root +
                                    "/images/view_01.png --match_threshold 0 --output " + out + " --visualize " + png));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto blocks = ReadRawMatchesText(out);
  ASSERT_EQ(blocks.size(), 1u);
  EXPECT_GT(blocks[0].matches.size(), 0u);
  // (The points' bounds before the clamp are the Matcher's tests'; here what the file holds.)
  for (const auto& m : blocks[0].matches) {
    EXPECT_TRUE(m.score > 0 && m.score <= 1) << m.score;
    EXPECT_TRUE(std::isfinite(m.x0) && std::isfinite(m.y0) && std::isfinite(m.x1) && std::isfinite(m.y1));
  }
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  const auto bad = RunCommand(Cgmatch("match-pair " + ex.root + "/images/view_00.png " + ex.root +
                                      "/images/missing.png --output " + out));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("missing.png: no such image file"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace cgmatch
