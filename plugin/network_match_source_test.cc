#include "plugin/network_match_source.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

// Four textured images; the network with random weights (the plumbing is what is tested).
struct Images {
  TempDir dir;
  Images() {
    cv::theRNG().state = 2;  // Fixed images whatever ran before; with random weights some draws match nothing.
    for (int i = 0; i < 4; ++i) {
      cv::Mat noise(96, 128, CV_8U);
      cv::randu(noise, 0, 255);
      cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.5);
      cv::imwrite(dir.File("i" + std::to_string(i) + ".png"), noise);
    }
  }
};

MatcherOptions RandomWeights() {
  MatcherOptions options;
  options.threshold = 0;
  return options;
}

// Pairs 0-1, 0-2, 0-3, 1-2: the cache runs each backbone once; a cap of 0 runs both for every
// pair; the matches are the same either way.
TEST(NetworkMatchSource, CacheRunsEachBackboneOnceAndZeroCachesNothing) {
  const Images images;
  const Matcher matcher(RandomWeights());
  const std::vector<ImagePair> pairs = {{"i0.png", "i1.png"}, {"i0.png", "i2.png"}, {"i0.png", "i3.png"}, {"i1.png", "i2.png"}};
  NetworkMatchSource cached(matcher, images.dir.path().string(), kDefaultFeatureCacheBytes);
  NetworkMatchSource uncached(matcher, images.dir.path().string(), 0);
  for (const ImagePair& pair : pairs) {
    const std::vector<RawMatch> a = cached.Load(pair), b = uncached.Load(pair);
    ASSERT_EQ(a.size(), b.size());
    ASSERT_GT(a.size(), 0u);
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].x1, b[i].x1);
      EXPECT_EQ(a[i].score, b[i].score);
    }
  }
  EXPECT_EQ(cached.num_extracted(), 4u);
  EXPECT_EQ(uncached.num_extracted(), 8u);
  EXPECT_THROW(cached.Load({"i0.png", "missing.png"}), PairSourceError);
}

// With the rotation chosen by co-visibility, a pair scored before it is matched is matched at
// the scored turn without scoring it again, and gives the matches of an unscored source.
TEST(NetworkMatchSource, MatchReusesTheScoredRotation) {
  const Images images;
  MatcherOptions options = RandomWeights();
  options.rotations = {0, 180};
  options.rotation_choice = RotationChoice::kCovisibility;
  const Matcher scoring(options), plain(options);
  NetworkMatchSource scored(scoring, images.dir.path().string(), kDefaultFeatureCacheBytes);
  NetworkMatchSource unscored(plain, images.dir.path().string(), kDefaultFeatureCacheBytes);
  const ImagePair pair{"i0.png", "i1.png"};
  const int rotation = scored.Covisibility(pair).rotation_deg;
  const double scoring_ms = scoring.StageMilliseconds().at("covisibility");
  const MatchResult a = scored.Match(pair), b = unscored.Match(pair);
  EXPECT_EQ(scoring.StageMilliseconds().at("covisibility"), scoring_ms);  // Not scored again.
  EXPECT_GT(plain.StageMilliseconds().at("covisibility"), 0);             // Scored to choose.
  EXPECT_EQ(a.rotation_deg, rotation);
  EXPECT_EQ(b.rotation_deg, rotation);
  ASSERT_EQ(a.scores.size(), b.scores.size());
  for (size_t i = 0; i < a.scores.size(); ++i) {
    EXPECT_EQ(a.keypoints1[i].x, b.keypoints1[i].x);
    EXPECT_EQ(a.scores[i], b.scores[i]);
  }
}

// A scale search adds an image's downscaled views when one of its pairs is searched: the cache
// counts them then, and a cap that held the plain features evicts down to the last two images.
TEST(NetworkMatchSource, CountsTheViewsAScaleSearchAdds) {
  const Images images;
  const Matcher plain_matcher(RandomWeights());
  MatcherOptions options = RandomWeights();
  options.scale_search = std::vector<double>{2};
  options.scale_search_every_pair = true;
  const Matcher searching_matcher(options);
  NetworkMatchSource plain(plain_matcher, images.dir.path().string(), kDefaultFeatureCacheBytes);
  NetworkMatchSource searching(searching_matcher, images.dir.path().string(), kDefaultFeatureCacheBytes);
  const ImagePair pair{"i0.png", "i1.png"};
  ASSERT_FALSE(plain.Match(pair).scale_searched);
  ASSERT_TRUE(searching.Match(pair).scale_searched);
  const size_t two_plain = plain.cached_bytes();
  // The images themselves (128 x 96 bytes each) and the views at half size.
  EXPECT_GT(searching.cached_bytes(), two_plain + 2 * 128 * 96);
  NetworkMatchSource capped(searching_matcher, images.dir.path().string(), two_plain);
  for (const ImagePair& p : std::vector<ImagePair>{{"i0.png", "i1.png"}, {"i2.png", "i3.png"}, {"i2.png", "i0.png"}}) {
    capped.Match(p);
    EXPECT_LE(capped.cached_bytes(), searching.cached_bytes() * 1.01) << p.name0 << " " << p.name1;
  }
  EXPECT_EQ(capped.num_extracted(), 5u);  // The second pair evicted i0 and i1; i2 stayed.
}

// Match() is the network's own output (COLMAP convention); Load() the same points in hloc's.
TEST(NetworkMatchSource, LoadIsMatchInHlocsConvention) {
  const Images images;
  const Matcher matcher(RandomWeights());
  NetworkMatchSource source(matcher, images.dir.path().string(), kDefaultFeatureCacheBytes);
  const MatchResult colmap = source.Match({"i0.png", "i1.png"});
  const std::vector<RawMatch> hloc = source.Load({"i0.png", "i1.png"});
  ASSERT_EQ(colmap.scores.size(), hloc.size());
  for (size_t i = 0; i < hloc.size(); ++i) {
    EXPECT_NEAR(HlocToColmap(hloc[i].x0), colmap.keypoints0[i].x, 1e-4);
    EXPECT_NEAR(HlocToColmap(hloc[i].y1), colmap.keypoints1[i].y, 1e-4);
  }
}

}  // namespace
}  // namespace cgmatch
