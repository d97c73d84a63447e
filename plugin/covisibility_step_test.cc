#include "plugin/covisibility_step.h"
#include "plugin/pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "db_io/colmap_database.h"
#include "db_io/hloc_files.h"
#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

// Four textured images, two of them crops of one texture (so that scores differ); the
// network with random weights (the plumbing is what is tested).
struct Images {
  TempDir dir;
  Images() {
    cv::theRNG().state = 12345;  // The same images whatever ran before in the process.
    cv::Mat big(160, 224, CV_8U);
    cv::randu(big, 0, 255);
    cv::GaussianBlur(big, big, cv::Size(0, 0), 1.5);
    cv::imwrite(dir.File("i0.png"), big(cv::Rect(0, 0, 128, 96)));
    cv::imwrite(dir.File("i1.png"), big(cv::Rect(16, 8, 128, 96)));
    for (int i = 2; i < 4; ++i) {
      cv::Mat noise(96, 128, CV_8U);
      cv::randu(noise, 0, 255);
      cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.0 + i);
      cv::imwrite(dir.File("i" + std::to_string(i) + ".png"), noise);
    }
  }
  std::string path() const { return dir.path().string(); }
};

const std::vector<ImagePair> kPairs = {{"i0.png", "i1.png"}, {"i0.png", "i2.png"}, {"i0.png", "i3.png"},
                                       {"i1.png", "i2.png"}, {"i1.png", "i3.png"}, {"i2.png", "i3.png"}};

MatcherOptions RandomWeights() {
  MatcherOptions options;
  options.config = "cgmatch_tiny";
  options.threshold = 0;
  return options;
}

// The exported maps are the attention's own: Match with confidence maps on and Covisibility
// give the same values, bit for bit, and the score is deterministic across matchers.
TEST(CovisibilityStep, MapsAreTheOnesTheAttentionUsesAndTheScoreIsDeterministic) {
  const Images images;
  MatcherOptions options = RandomWeights();
  options.confidence_maps = true;
  const Matcher matcher(options), again(RandomWeights());
  NetworkMatchSource source(matcher, images.path(), kDefaultFeatureCacheBytes);
  NetworkMatchSource other(again, images.path(), 0);
  for (const ImagePair& pair : kPairs) {
    const MatchResult matched = source.Match(pair);
    const CovisibilityResult scored = source.Covisibility(pair);
    ASSERT_FALSE(scored.confidence0.values.empty());
    EXPECT_EQ(scored.confidence0.values, matched.confidence0.values);
    EXPECT_EQ(scored.confidence1.values, matched.confidence1.values);
    EXPECT_EQ(scored.confidence0.width, 128 / 8);
    EXPECT_EQ(scored.score, other.Covisibility(pair).score);
    EXPECT_EQ(scored.score, CovisibilityScore(scored.stats));
    EXPECT_GT(scored.stats.mutual, 0.0);
  }
}

// ScorePairs writes every pair's maps; their file holds what the scores say.
TEST(CovisibilityStep, ScorePairsWritesTheMapsOfEveryPair) {
  const Images images;
  ScorePairsOptions options;
  options.image_path = images.path();
  options.pairs = kPairs;
  options.matcher = RandomWeights();
  options.confidence_output = images.dir.File("maps.h5");
  const ScorePairsResult result = ScorePairs(options);
  ASSERT_EQ(result.scores.size(), kPairs.size());
  EXPECT_EQ(result.num_backbone_runs, 4u);
  const ConfidenceMapsFile maps(options.confidence_output, ConfidenceMapsFile::Mode::kRead);
  for (const auto& s : result.scores) {
    const auto pair = maps.Read(s.pair.name0, s.pair.name1);
    ASSERT_TRUE(pair);
    EXPECT_EQ(pair->score, s.score);
    EXPECT_EQ(pair->map0.image_width, 128);
    EXPECT_EQ(pair->map1.height, 96 / 8);
    // The maps' own statistics (the mutual neighbours are not in the file).
    const CovisibilityStats from_file =
        CovisibilityStatsOf({pair->map0.width, pair->map0.height, pair->map0.values},
                            {pair->map1.width, pair->map1.height, pair->map1.values},
                            std::vector<int64_t>(pair->map0.values.size(), -1));
    EXPECT_EQ(from_file.q90, s.stats.q90);
    EXPECT_EQ(from_file.spread, s.stats.spread);
  }
}

TEST(CovisibilityStep, BestPairsPerQueryRanksByScoreThenName) {
  const std::vector<PairScore> scores = {{{"q1", "b"}, 0.5, {}}, {{"q1", "a"}, 0.5, {}}, {{"q1", "c"}, 0.9, {}},
                                         {{"q0", "a"}, 0.1, {}}, {{"q0", "b"}, 0.2, {}}};
  const auto pairs = BestPairsPerQuery(scores, 2);
  ASSERT_EQ(pairs.size(), 4u);
  EXPECT_EQ(pairs[0].name1, "c");
  EXPECT_EQ(pairs[1].name1, "a");  // The tie at 0.5 goes to the first name.
  EXPECT_EQ(pairs[2].name0, "q0");
  EXPECT_EQ(pairs[2].name1, "b");
  EXPECT_THROW(BestPairsPerQuery(scores, 0), std::invalid_argument);
}

// The match job's pre-pass: a selection that keeps everything matches what the job without
// it matches; a threshold keeps exactly SelectScoredPairs' pairs; a resumed run scores
// nothing again; another scorer's scores are refused; each backbone runs once (the cache
// serves the pre-pass and the matching).
TEST(CovisibilityStep, MatchJobPrePassKeepsSelectsAndResumes) {
  const Images images;
  const auto run = [&](const std::string& db, std::optional<PairSelection> selection, bool resume = false,
                       int resize_max = 1024, const std::string& confidence_output = "") {
    MatchImagesOptions options;
    options.confidence_output = confidence_output;
    options.database_path = images.dir.File(db);
    options.image_path = images.path();
    options.pairs = kPairs;
    options.matcher = RandomWeights();
    options.matcher.resize_max = resize_max;
    options.job.resume = resume;
    options.covisibility = selection;
    return MatchImagesIntoDatabase(options);
  };
  const auto matched_pairs = [&](const std::string& db) {
    const ColmapDatabase d(images.dir.File(db), ColmapDatabase::Mode::kOpenExisting);
    std::vector<std::pair<image_t, image_t>> pairs = d.ReadMatchedPairs();
    std::sort(pairs.begin(), pairs.end());
    return pairs;
  };
  run("plain.db", std::nullopt);
  const MatchImagesResult all = run("all.db", PairSelection{0, 0});
  EXPECT_EQ(all.num_pairs_scored, kPairs.size());
  EXPECT_EQ(all.num_pairs_pruned, 0u);
  EXPECT_EQ(all.num_backbone_runs, 4u);
  EXPECT_EQ(matched_pairs("all.db"), matched_pairs("plain.db"));

  ScorePairsOptions score_options;
  score_options.image_path = images.path();
  score_options.pairs = kPairs;
  score_options.matcher = RandomWeights();
  std::vector<double> scores;
  for (const auto& s : ScorePairs(score_options).scores) scores.push_back(s.score);
  std::vector<double> sorted = scores;
  std::sort(sorted.begin(), sorted.end());
  const PairSelection half{sorted[sorted.size() / 2], 0};
  const std::string maps_path = images.dir.File("pruned_maps.h5");
  const MatchImagesResult pruned = run("pruned.db", half, false, 1024, maps_path);
  const std::vector<ImagePair> want = SelectScoredPairs(kPairs, scores, half);
  // The exported maps are the matched pairs' (their scores are the pre-pass's), and only theirs.
  const ConfidenceMapsFile maps(maps_path, ConfidenceMapsFile::Mode::kRead);
  for (size_t i = 0; i < kPairs.size(); ++i) {
    const bool matched = std::any_of(want.begin(), want.end(), [&](const ImagePair& p) {
      return p.name0 == kPairs[i].name0 && p.name1 == kPairs[i].name1;
    });
    const auto exported = maps.Read(kPairs[i].name0, kPairs[i].name1);
    ASSERT_EQ(exported.has_value(), matched) << kPairs[i].name0 << " " << kPairs[i].name1;
    if (exported) EXPECT_EQ(exported->score, scores[i]);
  }
  ASSERT_LT(want.size(), kPairs.size());
  EXPECT_EQ(pruned.num_pairs_pruned, kPairs.size() - want.size());
  EXPECT_EQ(pruned.stats.num_pairs, want.size());
  EXPECT_EQ(matched_pairs("pruned.db").size(), want.size());

  const MatchImagesResult resumed = run("pruned.db", half, true);
  EXPECT_EQ(resumed.num_pairs_scored, 0u);
  EXPECT_EQ(resumed.num_pairs_pruned, pruned.num_pairs_pruned);
  EXPECT_EQ(resumed.stats.num_pairs_resumed, want.size());
  EXPECT_THROW(run("pruned.db", half, true, 64), std::runtime_error);
}

}  // namespace
}  // namespace cgmatch
