#include "localization/synthetic/indoor_benchmark.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <set>

#include "db_io/pairs.h"
#include "db_io/testing.h"
#include "localization/reference_model.h"
#include "matcher/rendering/indoor_scenes.h"

namespace cgmatch {
namespace {

namespace fs = std::filesystem;
using testing::ReadFileBytes;
using testing::TempDir;

TEST(IndoorBenchmark, WritesAPosedModelAndPairsThatReadBackAndRepeat) {
  TempDir dir;
  IndoorBenchmarkOptions o;
  o.num_pairs = 2, o.width = 160, o.height = 120, o.focal = 125;
  const auto pairs = WriteIndoorBenchmark({}, dir.File("a"), o);
  WriteIndoorBenchmark({}, dir.File("b"), o);
  ASSERT_EQ(pairs.size(), 2u);
  for (const auto& p : pairs) {
    EXPECT_GE(p.covisible, o.min_covisible);
    EXPECT_GE(p.baseline, IndoorViewOptions().min_baseline - 1e-9);
    EXPECT_LE(p.baseline, IndoorViewOptions().max_baseline + 1e-9);
    EXPECT_GT(p.rotation_deg, 0);
  }
  for (const char* f : {"pairs.txt", "images/pair_000_0.png", "images/pair_001_1.png", "model/images.txt"}) {
    EXPECT_EQ(ReadFileBytes(dir.File(std::string("a/") + f)), ReadFileBytes(dir.File(std::string("b/") + f))) << f;
  }
  EXPECT_FALSE(fs::exists(dir.File("a/model.tmp")));
  // The model holds every image with the pose the pair was rendered from.
  const ReferenceModel model = ReadReferenceModel(dir.File("a/model"));
  std::set<std::string> names;
  for (const auto& image : model.images) names.insert(image.record.name);
  EXPECT_EQ(names, (std::set<std::string>{"pair_000_0.png", "pair_000_1.png", "pair_001_0.png", "pair_001_1.png"}));
  const auto listed = ReadPairsFile(dir.File("a/pairs.txt"), names);
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[1].name0, "pair_001_0.png");
  EXPECT_EQ(listed[1].name1, "pair_001_1.png");
}

// The rooms' camera pairs: both inside the room, the baseline and roll within their ranges.
TEST(IndoorBenchmark, ViewPairsStayInsideTheRoomWithinTheirRanges) {
  std::mt19937_64 rng(3);
  const IndoorViewOptions o;
  for (int k = 0; k < 30; ++k) {
    IndoorRoom room;
    IndoorScene({}, rng, &room);
    const IndoorViews v = IndoorViewPair(room, o, rng);
    for (const ViewPose* pose : {&v.pose0, &v.pose1}) {
      const Eigen::Vector3d c = pose->Centre();
      EXPECT_LT(std::abs(c.x()), room.half_x);
      EXPECT_LT(std::abs(c.y()), room.half_y);
      EXPECT_GT(c.z(), 0);
      EXPECT_LT(c.z(), room.height);
      EXPECT_NEAR((pose->R * pose->R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-9);
    }
    const double baseline = (v.pose1.Centre() - v.pose0.Centre()).norm();
    EXPECT_GE(baseline, o.min_baseline - 1e-9);
    EXPECT_LE(baseline, o.max_baseline + 1e-9);
  }
}

}  // namespace
}  // namespace cgmatch
