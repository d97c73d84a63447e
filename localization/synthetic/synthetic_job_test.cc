#include "localization/synthetic/synthetic_job.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

namespace cgmatch {
namespace {

TEST(SyntheticJob, EveryImageHasItsNeighboursAndThePairsAreShuffled) {
  SyntheticJobOptions options;
  options.num_images = 100;
  options.neighbours = 20;
  const SyntheticJob job = MakeSyntheticJob(options);
  EXPECT_EQ(job.names.size(), 100u);
  EXPECT_EQ(job.pairs.size(), 90u * 10u + 45u);  // Each image with the next 10 (fewer at the end).
  std::map<std::string, size_t> count;
  for (const auto& p : job.pairs) ++count[p.name0], ++count[p.name1];
  EXPECT_EQ(count.at(job.names[50]), 20u);
  EXPECT_EQ(count.at(job.names[0]), 10u);
  options.shuffle_pairs = false;
  EXPECT_EQ(MakeSyntheticJob(options).pairs[0], (ImagePair{"cam000000.jpg", "cam000001.jpg"}));
  EXPECT_NE(job.pairs, MakeSyntheticJob(options).pairs);
}

// The known geometry: inliers move by the cameras' baseline along x and not at all along y,
// within the noise; outliers are the given share; the same pair gives the same matches.
TEST(SyntheticJob, MatchesFollowTheGeometryWithTheGivenNoiseAndOutliers) {
  SyntheticJobOptions options;
  options.matches_per_pair = 1000;
  options.outlier_ratio = 0.25;
  options.noise_px = 0.5;
  SyntheticMatchSource source(options);
  const ImagePair pair{"cam000010.jpg", "cam000014.jpg"};
  const auto matches = source.Load(pair);
  ASSERT_EQ(matches.size(), 1000u);
  EXPECT_EQ(SyntheticMatchSource(options).Load(pair).size(), matches.size());
  const auto again = SyntheticMatchSource(options).Load(pair);
  for (size_t i = 0; i < matches.size(); ++i) ASSERT_EQ(again[i].x0, matches[i].x0) << i;
  // Cameras 4 steps apart: view width on the wall / 20 per step, i.e. 640 / 20 px per step.
  const double shift = 4 * 640.0 / 20;
  size_t inliers = 0;
  for (const auto& m : matches) {
    EXPECT_TRUE(m.x0 >= -0.5f && m.x0 <= 639.5f && m.y1 >= -0.5f && m.y1 <= 479.5f);
    if (std::abs((m.x0 - m.x1) - shift) < 4 && std::abs(m.y0 - m.y1) < 4) ++inliers;
  }
  EXPECT_GE(inliers, 750u);
  EXPECT_LE(inliers, 760u);  // A few outliers fall on the geometry by chance.
  EXPECT_THROW(source.Load({"a.jpg", "cam000001.jpg"}), PairSourceError);
  options.outlier_ratio = 2;
  EXPECT_THROW(SyntheticMatchSource{options}, std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch
