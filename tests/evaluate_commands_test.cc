// The end-to-end examples of README through the real binary: `cgmatch demo` (rendered
// scene, nothing downloaded), held-out-view localization on fountain-P11 with the shipped
// weights, and the evaluation commands (tables and PNG plots).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "db_io/testing.h"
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

double Number(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) return -1;
  return std::stod(m[1]);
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
  EXPECT_NE(r.output.find("localized within (0.25 m, 2 deg): 100%"), std::string::npos) << r.output;
  EXPECT_GT(Number(r.output, R"(map: 6/6 images registered, (\d+) points)"), 500) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir.File("demo/poses.txt")));
}

TEST(Examples, FountainHeldOutViewsAreLocalizedWithTheShippedWeights) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  CGMATCH_REQUIRE_SHIPPED_WEIGHTS();
  TempDir dir;
  // The quick pair lists (22 pairs, not 52) keep this test far inside ctest's timeout on a
  // loaded 2-core machine; README's figures come from the full run of the same script.
  const auto r = RunCommand("FOUNTAIN_QUICK=1 CGMATCH=" + std::string(CGMATCH_BIN) + " bash " + CGMATCH_SOURCE_DIR +
                            "/scripts/fountain_localization.sh " + dir.File("fountain"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 queries: 3 localized, 0 with the top-1 fallback pose"), std::string::npos) << r.output;
  // Measured: all three within (0.25 m, 2 deg); median position error 2 mm, 0.018 degrees.
  EXPECT_NE(r.output.find("all               3        0         100.0%         100.0%         100.0%"),
            std::string::npos)
      << r.output;
  EXPECT_LT(Number(r.output, R"(100\.0%\s+([0-9.]+)m)"), 0.05) << r.output;
}

TEST(Examples, LiteWeightsRunWithTheConfigTheirMetadataNames) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  const std::string lite = std::string(CGMATCH_SOURCE_DIR) + "/weights/cgmatch_tiny_lite.safetensors";
  ASSERT_TRUE(std::filesystem::exists(lite)) << lite << " is missing (weights/ is part of the tree)";
  const auto r = RunCommand(Cgmatch("evaluate homography --dataset " + shared_dir + " --weights " + lite));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("cgmatch_tiny_lite ("), std::string::npos) << r.output;
  // Measured: MMA@3 0.362 (README model card).
  EXPECT_GT(Number(r.output, R"(MMA@3 ([0-9.]+))"), 0.33) << r.output;
  const auto wrong = RunCommand(Cgmatch("evaluate homography --dataset " + shared_dir + " --weights " + lite +
                                        " --config cgmatch_tiny"));
  EXPECT_EQ(wrong.exit_code, 1);
  EXPECT_NE(wrong.output.find("trained for config 'cgmatch_tiny_lite', not 'cgmatch_tiny'"), std::string::npos)
      << wrong.output;
}

// Known affine warps of graf's first image. Measured with the shipped weights: mean MMA@0.5
// 0.424 with ELoFTR's expectation (stage-2 offsets within ~0.03 px of the pixel grid), 0.673
// with the quadratic fit, 0.862 with the quadratic fit and patch refinement (the shipped file's
// default); SIFT 0.909 (README "Sub-pixel refinement").
TEST(Examples, WarpEvaluationMeasuresSubpixelAccuracy) {
  CGMATCH_REQUIRE_SHARED("homography/oxford_graf");
  const std::string image = shared_dir + "/img1.png";
  const auto expectation =
      RunCommand(Cgmatch("evaluate warps --image " + image + " --subpixel expectation --refinement none"));
  ASSERT_EQ(expectation.exit_code, 0) << expectation.output;
  const auto quadratic = RunCommand(Cgmatch("evaluate warps --image " + image + " --subpixel quadratic --refinement none"));
  ASSERT_EQ(quadratic.exit_code, 0) << quadratic.output;
  EXPECT_NE(quadratic.output.find("quadratic sub-pixel fit"), std::string::npos) << quadratic.output;
  for (const char* row : {"shift 3.25,1.75", "shift 0.5,0.5", "rotate 15", "scale 0.8 rotate 10"}) {
    EXPECT_NE(expectation.output.find(row), std::string::npos) << row;
  }
  const double e = Number(expectation.output, R"(mean MMA@0.5 ([0-9.]+))");
  const double q = Number(quadratic.output, R"(mean MMA@0.5 ([0-9.]+))");
  EXPECT_GT(e, 0.3) << expectation.output;
  EXPECT_GT(q, e + 0.1) << quadratic.output;
  // The half-pixel shift: on the grid, every match is ~0.7 px off; the fit moves them.
  EXPECT_GT(Number(quadratic.output, R"(shift 0\.5,0\.5\s+\d+\s+[0-9.]+\s+([0-9.]+))"), 0.5) << quadratic.output;
  const auto shipped = RunCommand(Cgmatch("evaluate warps --image " + image));
  ASSERT_EQ(shipped.exit_code, 0) << shipped.output;
  EXPECT_NE(shipped.output.find("quadratic sub-pixel fit, patch refinement"), std::string::npos) << shipped.output;
  EXPECT_GT(Number(shipped.output, R"(mean MMA@0.5 ([0-9.]+))"), q + 0.1) << shipped.output;
  const auto sift = RunCommand(Cgmatch("evaluate warps --image " + image + " --method sift"));
  ASSERT_EQ(sift.exit_code, 0) << sift.output;
  EXPECT_GT(Number(sift.output, R"(mean MMA@0.5 ([0-9.]+))"), 0.8) << sift.output;
  // SIFT localises without a grid: its median signed error on a pure shift is near zero
  // (nan, or a sign slip in the column, would fail).
  EXPECT_LT(std::abs(Number(sift.output, R"(shift 3\.25,1\.75(?:\s+\S+){6}\s+(-?[0-9.]+),)")), 0.1) << sift.output;
  EXPECT_LT(std::abs(Number(sift.output, R"(shift 3\.25,1\.75(?:\s+\S+){6}\s+-?[0-9.]+,\s*(-?[0-9.]+))")), 0.1)
      << sift.output;
  // The control: SIFT's matches through the same patch refinement (measured 0.909 → 0.943).
  const auto sift_refined = RunCommand(Cgmatch("evaluate warps --image " + image + " --method sift --refinement patch"));
  ASSERT_EQ(sift_refined.exit_code, 0) << sift_refined.output;
  EXPECT_NE(sift_refined.output.find("OpenCV SIFT + ratio 0.8 + patch refinement"), std::string::npos)
      << sift_refined.output;
  EXPECT_GT(Number(sift_refined.output, R"(mean MMA@0.5 ([0-9.]+))"),
            Number(sift.output, R"(mean MMA@0.5 ([0-9.]+))") + 0.01)
      << sift_refined.output;
  const auto missing = RunCommand(Cgmatch("evaluate warps --image " + shared_dir + "/no_such.png"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.output.find("no_such.png: cannot read the image"), std::string::npos) << missing.output;
}

TEST(Examples, PairEvaluationPrintsAucAndWritesAPlot) {
  CGMATCH_REQUIRE_SHARED("multiview/strecha_fountain-P11");
  TempDir dir;
  std::ofstream(dir.File("pairs.txt")) << "0000.jpg 0001.jpg\n0004.jpg 0005.jpg\n";
  const auto r = RunCommand(Cgmatch("evaluate pairs --model_path " + shared_dir + "/colmap_gt_model --image_path " +
                                    shared_dir + "/images --method sift --pairs " + dir.File("pairs.txt") +
                                    " --plot " + dir.File("pairs.png")));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Measured: SIFT's pose errors on these neighbours are below 0.2 degrees.
  EXPECT_GT(Number(r.output, R"(@5 ([0-9.]+))"), 0.9) << r.output;
  EXPECT_GT(Number(r.output, R"(precision ([0-9.]+) \|)"), 0.9) << r.output;
  EXPECT_NE(r.output.find("| 2 pairs"), std::string::npos) << r.output;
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

// The issue's "periodic validation on a fixed set (generated pairs + graf)": a two-step run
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
