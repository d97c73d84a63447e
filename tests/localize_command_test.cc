// cgmatch split-model / localize / evaluate localization through the real binary: the
// temple set with its ground-truth cameras, a map triangulated from synthetic matches
// of 14 views, two held-out queries, and the failure cases (malformed query lists,
// unknown images, a query without matches).
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "db_io/pairs.h"
#include "db_io/query_list.h"
#include "db_io/raw_matches_text.h"
#include "db_io/testing.h"
#include "localization/evaluation/localization_evaluation.h"
#include "localization/localization_log.h"
#include "localization/synthetic/synthetic_scene.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

using testing::Cgmatch;
using testing::RunCommand;
using testing::TempDir;

// The whitespace-separated fields of the printed table's row that starts with `label`
// (empty when there is none): the figures, whatever the column widths.
std::vector<std::string> TableRow(const std::string& output, const std::string& label) {
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream words(line);
    std::vector<std::string> fields;
    for (std::string w; words >> w;) fields.push_back(w);
    if (!fields.empty() && fields[0] == label) return fields;
  }
  return {};
}

SyntheticMatchOptions MatchOptions() {
  SyntheticMatchOptions options;
  options.num_points = 4000;
  options.noise_px = 0.5;
  options.outlier_ratio = 0.2;
  options.seed = 1;
  return options;
}

struct TempleMap {
  TempDir dir;
  std::string gt, images, split, map, queries, pairs_loc;
  explicit TempleMap(const std::string& shared_dir) {
    images = shared_dir;
    gt = shared_dir + "/colmap_gt_model";
    split = dir.File("split");
    map = dir.File("map");
    queries = split + "/queries_with_intrinsics.txt";
    pairs_loc = split + "/pairs_loc.txt";
    const std::string db = dir.File("db.db"), pairs = dir.File("pairs.txt"), matches = dir.File("matches.txt");
    Run("split-model --model_path " + gt + " --query_names templeSR0004.png,templeSR0011.png --output_path " + split);
    Run("database create --database_path " + db + " --reference_path " + split + "/reference");
    Run("pairs sequential --database_path " + db + " --window 3 --output_path " + pairs);
    // Matches from the full GT model, so the map and the queries see the same 3D points.
    WriteRawMatchesText(matches, SynthesizeMatches(gt, ReadPairsFile(pairs, {}), MatchOptions()));
    Run("import-matches --database_path " + db + " --matches_path " + matches);
    Run("verify --database_path " + db + " --reference_path " + split + "/reference");
    Run("triangulate --database_path " + db + " --reference_path " + split + "/reference --output_path " + map);
  }
  void Run(const std::string& args) const {
    const auto r = RunCommand(Cgmatch(args));
    ASSERT_EQ(r.exit_code, 0) << args << "\n" << r.output;
  }
  // Query-to-database matches for every localization pair; `empty_query` gets none.
  std::string LocMatches(const std::string& empty_query = "") const {
    auto blocks = SynthesizeMatches(gt, ReadPairsFile(pairs_loc, {}), MatchOptions());
    for (auto& b : blocks) {
      if (b.pair.name0 == empty_query) b.matches.clear();
    }
    const std::string path = dir.File("loc_matches.txt");
    WriteRawMatchesText(path, blocks);
    return path;
  }
  testing::CommandResult Localize(const std::string& matches, const std::string& extra = "") const {
    return RunCommand(Cgmatch("localize --reference_path " + map + " --queries " + queries + " --pairs " + pairs_loc +
                              " --matches_path " + matches + " --output_path " + dir.File("poses.txt") + " " + extra));
  }
};

TEST(LocalizeCommand, HeldOutTempleViewsAreLocalizedAgainstTheTriangulatedMap) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleMap t(shared_dir);
  const auto r = t.Localize(t.LocMatches());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 queries: 2 localized, 0 with the top-1 fallback pose"), std::string::npos) << r.output;
  const auto poses = ReadPoses(t.dir.File("poses.txt"));
  const auto gt = ReadGroundTruthPoses(t.gt);
  for (const char* name : {"templeSR0004.png", "templeSR0011.png"}) {
    const PoseError e = ComparePoses(poses.at(name), gt.at(name));
    std::printf("%s: position error %.6f, rotation error %.4f deg\n", name, e.position, e.rotation_deg);
    // The temple cameras are about 0.6 units from the object; 0.5 px noise and 20 %
    // outliers. Measured: position 3e-5 and 1.4e-5, rotation 0.003 deg.
    EXPECT_LT(e.position, 1e-3) << name;
    EXPECT_LT(e.rotation_deg, 0.1) << name;
  }
  const auto eval = RunCommand(Cgmatch("evaluate localization --poses " + t.dir.File("poses.txt") + " --gt " + t.gt +
                                       " --queries " + t.queries + " --thresholds '0.001,0.1;0.01,1'"));
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const std::vector<std::string> all = TableRow(eval.output, "all");
  ASSERT_GE(all.size(), 5u) << eval.output;
  EXPECT_EQ(std::vector<std::string>(all.begin(), all.begin() + 5),
            (std::vector<std::string>{"all", "2", "0", "100.0%", "100.0%"}))
      << eval.output;
}

TEST(LocalizeCommand, AQueryWithoutMatchesGetsTheTopRetrievedPoseAndTheLogSaysSo) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleMap t(shared_dir);
  const auto r = t.Localize(t.LocMatches("templeSR0011.png"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 queries: 1 localized, 1 with the top-1 fallback pose"), std::string::npos) << r.output;
  const auto log = LocalizationLog::Read(t.dir.File("poses.txt_log.csv"));
  ASSERT_EQ(log.size(), 2u);
  EXPECT_EQ(log[1].name, "templeSR0011.png");
  EXPECT_TRUE(log[1].used_fallback);
  EXPECT_EQ(log[1].failure, "only 0 2D-3D correspondences");
  const std::string top = ReadPairsFile(t.pairs_loc, {})[14].name1;  // First pair of the second query.
  EXPECT_EQ(log[1].fallback_image, top);
  const auto gt = ReadGroundTruthPoses(t.gt);
  EXPECT_NEAR(ComparePoses(ReadPoses(t.dir.File("poses.txt")).at("templeSR0011.png"), gt.at(top)).position, 0, 1e-12);

  // --resume keeps what the log holds: no query runs again, same poses.
  const auto again = t.Localize(t.LocMatches(), "--resume");
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_NE(again.output.find("1 localized, 1 with the top-1 fallback pose"), std::string::npos) << again.output;
}

TEST(LocalizeCommand, BadQueryListsAndPairsAreClearErrors) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempleMap t(shared_dir);
  const std::string matches = t.LocMatches();
  std::ofstream(t.queries) << "templeSR0004.png PINHOLE 640 480 1520.4 1525.9 302.32\n";
  auto r = t.Localize(matches);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(t.queries + ":1: camera model PINHOLE takes 4 parameters, found 3"), std::string::npos)
      << r.output;

  std::ofstream(t.queries) << "templeSR0004.png PINHOLE 640 480 1520.4 1525.9 302.32 246.87\n";
  std::ofstream(t.pairs_loc) << "templeSR0004.png templeSR0001.png\ntempleSR0004.png nothere.png\n";
  r = t.Localize(matches);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(t.pairs_loc + ":2: unknown image 'nothere.png'"), std::string::npos) << r.output;

  // A held-out query is not in the map: pairing it as a database image is refused.
  std::ofstream(t.pairs_loc) << "templeSR0004.png templeSR0011.png\n";
  r = t.Localize(matches);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("unknown image 'templeSR0011.png'"), std::string::npos) << r.output;

  r = RunCommand(Cgmatch("localize --reference_path " + t.split + "/reference --queries " + t.queries + " --pairs " +
                         t.pairs_loc + " --matches_path " + matches + " --output_path " + t.dir.File("p.txt")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("the reference model has no 3D points (triangulate it first)"), std::string::npos)
      << r.output;

  // A query coordinate outside the 640x480 query image: an error naming the line.
  std::ofstream(t.pairs_loc) << "templeSR0004.png templeSR0001.png\n";
  const std::string outside = t.dir.File("outside.txt");
  std::ofstream(outside) << "templeSR0004.png templeSR0001.png\n320 240 300 200 0.9\n# a comment\n700.5 10 10 10 0.9\n";
  r = t.Localize(outside);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find(outside + ":4: pair 'templeSR0004.png templeSR0001.png', match 1 (700.5, 10) -> (10, 10) "
                                    "lies outside the images (query 640x480"),
            std::string::npos)
      << r.output;
}

TEST(LocalizeCommand, EvaluationCountsMissingQueriesAsFailures) {
  CGMATCH_REQUIRE_SHARED("multiview/middlebury_templeSparseRing");
  TempDir dir;
  const std::string gt = shared_dir + "/colmap_gt_model";
  const auto poses = ReadGroundTruthPoses(gt);
  WritePoses(dir.File("poses.txt"), {{"templeSR0001.png", poses.at("templeSR0001.png")}});
  std::ofstream(dir.File("day.txt")) << "templeSR0001.png\ntempleSR0002.png\n";
  std::ofstream(dir.File("night.txt")) << "templeSR0001.png\n";
  auto r = RunCommand(Cgmatch("evaluate localization --poses " + dir.File("poses.txt") + " --gt " + gt +
                              " --subset day=" + dir.File("day.txt") + " --subset night=" + dir.File("night.txt")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<std::string> day = TableRow(r.output, "day"), night = TableRow(r.output, "night");
  ASSERT_GE(day.size(), 6u) << r.output;
  EXPECT_EQ(std::vector<std::string>(day.begin(), day.begin() + 6),
            (std::vector<std::string>{"day", "2", "1", "50.0%", "50.0%", "50.0%"}));
  ASSERT_GE(night.size(), 4u) << r.output;
  EXPECT_EQ(std::vector<std::string>(night.begin(), night.begin() + 4),
            (std::vector<std::string>{"night", "1", "0", "100.0%"}));
  // The library's figures behind the table: the missing query counts as a failure.
  const auto subsets = EvaluateLocalization(ReadPoses(dir.File("poses.txt")), poses,
                                            {{"day", {"templeSR0001.png", "templeSR0002.png"}}}, {});
  ASSERT_EQ(subsets.size(), 1u);
  EXPECT_EQ(subsets[0].num_missing, 1u);
  EXPECT_EQ(subsets[0].recall, (std::vector<double>{0.5, 0.5, 0.5}));
  r = RunCommand(Cgmatch("evaluate localization --poses " + dir.File("poses.txt") + " --gt " + gt));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("give --queries or at least one --subset"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace cgmatch
