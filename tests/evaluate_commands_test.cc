// The end-to-end examples of README through the real binary: `cgmatch demo` (rendered
// scene, nothing downloaded), held-out-view localization on fountain-P11 with the shipped
// weights, and the evaluation commands' files and errors. Results are read back from the
// files the commands write; the benchmarks' figures are asserted on in evaluation_test.cc.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "db_io/testing.h"
#include "localization/evaluation/benchmarks.h"
#include "localization/localization_log.h"
#include "tests/integration_util.h"

namespace cgmatch {
namespace {

using testing::Cgmatch;
using testing::RunCommand;
using testing::TempDir;

const std::string kShippedWeights = std::string(CGMATCH_SOURCE_DIR) + "/weights/cgmatch_tiny.safetensors";

#define CGMATCH_REQUIRE_SHIPPED_WEIGHTS()                                                       \
  if (!std::filesystem::exists(kShippedWeights)) {                                              \
    FAIL() << kShippedWeights << " is missing (weights/ is part of the tree)";       \
  }

bool IsPng(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  return in && std::string(magic + 1, 3) == "PNG";
}

TEST(Examples, DemoLocalizesTheHeldOutRenderedViews) {
  CGMATCH_REQUIRE_SHIPPED_WEIGHTS();
  TempDir dir;
  const auto r = RunCommand(Cgmatch("demo --output_path " + dir.File("demo")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Measured with the shipped weights: both queries within 2 cm and 0.1 degrees.
  LocalizationBenchmarkOptions evaluation;
  evaluation.poses_path = dir.File("demo/poses.txt");
  evaluation.gt_path = dir.File("demo/gt_model");
  evaluation.queries_path = dir.File("demo/queries_with_intrinsics.txt");
  const auto results = EvaluateLocalizationFiles(evaluation);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].num_queries, 2u);
  EXPECT_EQ(results[0].num_missing, 0u);
  EXPECT_EQ(results[0].recall[0], 1.0);
  EXPECT_LT(results[0].median_position, 0.05);
  const ModelStats map = AnalyzeModel(dir.File("demo/map"));
  EXPECT_EQ(map.num_registered, 6u);
  EXPECT_GT(map.num_points, 500u);
}

TEST(Examples, FountainHeldOutViewsAreLocalizedWithTheShippedWeights) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  CGMATCH_REQUIRE_SHIPPED_WEIGHTS();
  TempDir dir;
  // The quick pair lists (22 pairs, not 52) keep this test far inside ctest's timeout on a
  // loaded 2-core machine; README's figures come from the full run of the same script.
  const auto r = RunCommand("FOUNTAIN_QUICK=1 CGMATCH=" + std::string(CGMATCH_BIN) + " bash " + CGMATCH_SOURCE_DIR +
                            "/scripts/benchmarks/fountain_localization.sh " + dir.File("fountain"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<QueryResult> log = LocalizationLog::Read(dir.File("fountain/poses.txt_log.csv"));
  ASSERT_EQ(log.size(), 3u);
  for (const QueryResult& q : log) {
    EXPECT_TRUE(q.has_pose) << q.name;
    EXPECT_FALSE(q.used_fallback) << q.name;
  }
  // Measured: all three within (0.25 m, 2 deg); median position error 2 mm, 0.018 degrees.
  LocalizationBenchmarkOptions evaluation;
  evaluation.poses_path = dir.File("fountain/poses.txt");
  evaluation.gt_path = shared_dir + "/colmap_gt_model";
  evaluation.queries_path = dir.File("fountain/queries_with_intrinsics.txt");
  const auto results = EvaluateLocalizationFiles(evaluation);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].num_queries, 3u);
  EXPECT_EQ(results[0].recall, (std::vector<double>{1, 1, 1}));
  EXPECT_LT(results[0].median_position, 0.05);
}

// The numbers are evaluation_test.cc's; here the command's exit codes and its error line.
TEST(Examples, EvaluateCommandsRunAndRefuseBadInputInOneLine) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  TempDir dir;
  const std::string lite = std::string(CGMATCH_SOURCE_DIR) + "/weights/cgmatch_tiny_lite.safetensors";
  ASSERT_TRUE(std::filesystem::exists(lite)) << lite << " is missing (weights/ is part of the tree)";
  const auto wrong = RunCommand(Cgmatch("evaluate homography --dataset " + shared_dir + " --weights " + lite +
                                        " --config cgmatch_tiny"));
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.output.find("trained for config 'cgmatch_tiny_lite', not 'cgmatch_tiny'"), std::string::npos)
      << wrong.output;
  const auto homography = RunCommand(Cgmatch("evaluate homography --dataset " + shared_dir + " --method sift --plot " +
                                             dir.File("mma.png")));
  ASSERT_EQ(homography.exit_code, 0) << homography.output;
  EXPECT_TRUE(IsPng(dir.File("mma.png")));
  const auto bad = RunCommand(Cgmatch("evaluate homography --dataset /nonexistent --method sift"));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("no img1.png"), std::string::npos) << bad.output;
  const auto warps = RunCommand(Cgmatch("evaluate warps --method sift --image " + shared_dir + "/img1.png --keep " +
                                        dir.File("warps")));
  ASSERT_EQ(warps.exit_code, 0) << warps.output;
  EXPECT_TRUE(std::filesystem::exists(dir.File("warps/warp3.png")));
  const auto missing = RunCommand(Cgmatch("evaluate warps --image " + shared_dir + "/no_such.png"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("no_such.png: cannot read the image"), std::string::npos) << missing.output;
}

TEST(Examples, PairEvaluationWritesAPlot) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  TempDir dir;
  std::ofstream(dir.File("pairs.txt")) << "0000.jpg 0001.jpg\n0004.jpg 0005.jpg\n";
  const auto r = RunCommand(Cgmatch("evaluate pairs --model_path " + shared_dir + "/colmap_gt_model --image_path " +
                                    shared_dir + "/images --method sift --pairs " + dir.File("pairs.txt") +
                                    " --plot " + dir.File("pairs.png")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(IsPng(dir.File("pairs.png")));
  const auto bad = RunCommand(Cgmatch("evaluate pairs --model_path " + shared_dir + "/colmap_gt_model --image_path " +
                                      shared_dir + "/images --method orb"));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("--method must be cgmatch or sift"), std::string::npos) << bad.output;
}

TEST(Examples, TrainingPlotReadsARunLog) {
  TempDir dir;
  {
    std::ofstream log(dir.File("log.csv"));
    log << "step,kind,lr,loss,coarse,fine,subpixel,confidence,precision,recall,fine_error_px,seconds\n";
    for (int s = 1; s <= 300; ++s) log << s << ",train,0.001," << 10.0 / s << ",1,1,1,1,0.5,0.5,1," << s << "\n";
    log << "300,val,0.001,2,1,1,1,1,0.6,0.4,1,300\n";
  }
  const auto r = RunCommand(Cgmatch("plot-training --log " + dir.File("log.csv") + " --output " + dir.File("c.png")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(IsPng(dir.File("c.png")));
  std::ofstream(dir.File("other.csv")) << "a,b\n1,2\n";
  const auto bad = RunCommand(Cgmatch("plot-training --log " + dir.File("other.csv") + " --output " + dir.File("d.png")));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("not a cgmatch training log"), std::string::npos) << bad.output;
}

// The "periodic validation on a fixed set (generated pairs + graf)": a two-step run
// whose config names graf writes one real_validation.csv row per validation.
TEST(Examples, TrainingValidatesOnGraf) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  const std::string photos = ::cgmatch::testing::SharedData() + "/train_photos/kodak24";
  TempDir dir;
  auto config = [&](const std::string& dataset) {
    const std::string path = dir.File("train.json");
    std::ofstream(path) << "{\"photo_dirs\": [\"" << photos << "\"], \"steps\": 2, \"warmup_steps\": 1, "
                        << "\"checkpoint_every\": 2, \"validate_every\": 2, \"validation_pairs\": 1, "
                        << "\"num_threads\": 1, \"data\": {\"width\": 128, \"height\": 96}, "
                        << "\"validation_homography_dataset\": \"" << dataset << "\"}";
    return path;
  };
  const auto r = RunCommand(Cgmatch("train --config " + config(shared_dir) + " --output_path " + dir.File("run")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream log(dir.File("run/real_validation.csv"));
  std::string header, row, extra;
  std::getline(log, header);
  std::getline(log, row);
  EXPECT_EQ(header, "step,mma1,mma3,mma5,mma10,corner_auc3,corner_auc5,corner_auc10");
  EXPECT_FALSE(std::getline(log, extra)) << extra;
  ASSERT_EQ(row.rfind("2,", 0), 0u) << row;
  std::stringstream fields(row.substr(2));
  std::vector<double> values;
  for (std::string v; std::getline(fields, v, ',');) values.push_back(std::stod(v));
  ASSERT_EQ(values.size(), 7u) << row;
  for (double v : values) EXPECT_TRUE(v >= 0 && v <= 1) << row;
  for (size_t i = 1; i < 4; ++i) EXPECT_GE(values[i], values[i - 1]) << row;  // MMA grows with the threshold.
  // A folder that is not a sequence is refused before any training.
  const auto bad = RunCommand(Cgmatch("train --config " + config(dir.File("nowhere")) + " --output_path " +
                                      dir.File("run2")));
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.output.find("nowhere: no img1.png"), std::string::npos) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(dir.File("run2/checkpoint.pt")));
}

}  // namespace
}  // namespace cgmatch
