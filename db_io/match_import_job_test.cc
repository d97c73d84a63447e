#include "db_io/match_import_job.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <random>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::CanonicalDump;
using testing::TempDir;

// Tracks: point k is seen at a fixed position in every image, so every pair's matches
// come from the same tracks and must chain through shared keypoints.
class TrackSource : public MatchSource {
 public:
  TrackSource(const std::vector<std::string>& names, int num_tracks, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(1, 199);
    for (int k = 0; k < num_tracks; ++k) {
      for (const auto& n : names) positions_[n].push_back({u(rng), u(rng)});
    }
  }
  std::vector<RawMatch> Load(const ImagePair& pair) override {
    ++loads;
    if (fail_on == loads) throw std::runtime_error("simulated crash");
    if (broken.count(pair.name0 + pair.name1)) throw PairSourceError("broken pair " + pair.name0);
    std::vector<RawMatch> m;
    const auto& p0 = positions_.at(pair.name0);
    const auto& p1 = positions_.at(pair.name1);
    for (size_t k = 0; k < p0.size(); ++k) m.push_back({p0[k].x, p0[k].y, p1[k].x, p1[k].y, 0.5f});
    return m;
  }
  std::map<std::string, std::vector<Keypoint>> positions_;
  int loads = 0;
  int fail_on = -1;
  std::set<std::string> broken;
};

const std::vector<std::string> kNames = {"a.png", "b.png", "c.png", "d.png"};

void AddImages(ColmapDatabase& db) {
  const camera_t cam = db.AddCamera(CameraFromImageSize("SIMPLE_RADIAL", 200, 200, std::nullopt));
  for (const auto& n : kNames) db.AddImage(n, cam);
}

std::string RunJob(const std::string& path, const std::vector<ImagePair>& pairs, MatchImportOptions options = {},
                   unsigned seed = 7) {
  ColmapDatabase db(path, ColmapDatabase::Mode::kCreateIfMissing);
  if (db.ReadImages().empty()) AddImages(db);
  TrackSource source(kNames, 40, seed);
  MatchImportJob(&db, pairs, options).Run(source);
  return CanonicalDump(db);
}

TEST(MatchImportJob, TracksMergeAcrossPairs) {
  TempDir dir;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  TrackSource source(kNames, 40, 7);
  const auto stats = MatchImportJob(&db, {{"a.png", "b.png"}, {"b.png", "c.png"}}, {}).Run(source);
  EXPECT_EQ(stats.num_pairs, 2u);
  EXPECT_EQ(stats.num_images_written, 3u);
  const image_t a = db.FindImage("a.png")->image_id, b = db.FindImage("b.png")->image_id,
                c = db.FindImage("c.png")->image_id;
  const auto ab = db.ReadMatches(a, b), bc = db.ReadMatches(b, c);
  EXPECT_GT(ab.size(), 30u);  // A few tracks collide in a cell and lose to the one-to-one rule.
  // Follow every track a -> b -> c: the b keypoint of a-b must be the one c is matched to.
  std::map<uint32_t, uint32_t> b_to_c;
  for (const auto& m : bc) b_to_c[m.idx1] = m.idx2;
  size_t chained = 0;
  for (const auto& m : ab) chained += b_to_c.count(m.idx2);
  EXPECT_GE(chained, ab.size() - 3);
  // Keypoints are within max_error of the true positions of their tracks.
  const auto kb = db.ReadKeypoints(b);
  for (const auto& m : ab) {
    double best = 1e9;
    for (const auto& p : source.positions_["b.png"]) best = std::min<double>(best, std::hypot(p.x - kb[m.idx2].x, p.y - kb[m.idx2].y));
    EXPECT_LE(best, 4.0);
  }
  EXPECT_FALSE(db.ExistsMatches(a, c));
  EXPECT_FALSE(db.ExistsKeypoints(db.FindImage("d.png")->image_id));
  EXPECT_EQ(ReadKeypointScores(db, b).size(), kb.size());
  EXPECT_EQ(ReadMatchScores(db, a, b).size(), ab.size());
  EXPECT_EQ(db.CountRows("cgmatch_staged_matches"), 0u);
}

TEST(MatchImportJob, ResultDoesNotDependOnPairOrder) {
  TempDir dir;
  const std::vector<ImagePair> forward = {{"a.png", "b.png"}, {"b.png", "c.png"}, {"a.png", "c.png"}, {"c.png", "d.png"}};
  const std::vector<ImagePair> shuffled = {{"d.png", "c.png"}, {"c.png", "a.png"}, {"b.png", "a.png"}, {"c.png", "b.png"}};
  EXPECT_SAME_DUMP(RunJob(dir.File("1.db"), forward), RunJob(dir.File("2.db"), shuffled));
}

// Pairs matched elsewhere arrive in an order of their producer's (MPI ranks): any order, and
// interleaved failures, give the database of the job's own order; a pair the job does not
// wait for is refused.
class ShuffledStream : public MatchStream {
 public:
  ShuffledStream(MatchSource& source, unsigned seed) : source_(source), rng_(seed) {}
  void Begin(const std::vector<ImagePair>& pairs, const std::vector<size_t>& pending) override {
    pairs_ = pairs;
    pending_ = pending;
    std::shuffle(pending_.begin(), pending_.end(), rng_);
  }
  Arrival Next() override {
    Arrival a;
    if (bogus_) {  // A pair the job is not waiting for: one it has had already.
      a.pair = pending_.at(0);
      return a;
    }
    a.pair = pending_.at(next_++);
    try {
      a.matches = source_.Load(pairs_.at(a.pair));
    } catch (const PairSourceError& e) {
      a.failure = e.what();
    }
    return a;
  }
  bool bogus_ = false;

 private:
  MatchSource& source_;
  std::mt19937 rng_;
  std::vector<ImagePair> pairs_;
  std::vector<size_t> pending_;
  size_t next_ = 0;
};

TEST(MatchImportJob, ArrivalOrderDoesNotChangeTheDatabase) {
  TempDir dir;
  const std::vector<ImagePair> pairs = {{"a.png", "b.png"}, {"c.png", "a.png"}, {"b.png", "c.png"},
                                        {"d.png", "b.png"}, {"c.png", "d.png"}, {"a.png", "d.png"}};
  MatchImportOptions options;
  options.skip_failed_pairs = true;
  std::string reference;
  MatchImportStats in_order;
  {
    ColmapDatabase db(dir.File("order.db"), ColmapDatabase::Mode::kCreateIfMissing);
    AddImages(db);
    TrackSource source(kNames, 40, 7);
    source.broken = {"d.pngb.png"};
    in_order = MatchImportJob(&db, pairs, options).Run(source);
    reference = testing::ExactDump(db);
  }
  EXPECT_EQ(in_order.num_pairs_failed, 1u);
  EXPECT_GE(in_order.most_staged_pairs, 1u);
  EXPECT_LE(in_order.most_staged_pairs, pairs.size());
  EXPECT_EQ(in_order.most_staged_bytes % sizeof(RawMatch), 0u);
  for (unsigned seed = 1; seed <= 4; ++seed) {
    ColmapDatabase db(dir.File("s" + std::to_string(seed) + ".db"), ColmapDatabase::Mode::kCreateIfMissing);
    AddImages(db);
    TrackSource source(kNames, 40, 7);
    source.broken = {"d.pngb.png"};
    ShuffledStream stream(source, seed);
    const auto stats = MatchImportJob(&db, pairs, options).Run(stream);
    EXPECT_EQ(stats.num_matches_written, in_order.num_matches_written);
    EXPECT_EQ(db.CountRows("cgmatch_staged_matches"), 0u);
    EXPECT_SAME_DUMP(testing::ExactDump(db), reference);
  }
  ColmapDatabase db(dir.File("bogus.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  TrackSource source(kNames, 40, 7);
  ShuffledStream stream(source, 1);
  MatchImportJob job(&db, pairs, {});
  stream.bogus_ = true;
  try {
    job.Run(stream);
    ADD_FAILURE() << "a pair delivered twice was taken";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("which the job does not wait for"), std::string::npos) << e.what();
  }
}

TEST(MatchImportJob, ResumeAfterACrashGivesTheUninterruptedResult) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  const std::string expected = RunJob(dir.File("full.db"), pairs);
  for (int crash_at : {1, 3, 6}) {
    const std::string path = dir.File("crash" + std::to_string(crash_at) + ".db");
    {
      ColmapDatabase db(path, ColmapDatabase::Mode::kCreateIfMissing);
      AddImages(db);
      TrackSource source(kNames, 40, 7);
      source.fail_on = crash_at;
      EXPECT_THROW(MatchImportJob(&db, pairs, {}).Run(source), std::runtime_error);
      EXPECT_EQ(db.connection().IntegrityCheck(), "ok");
    }
    {
      // Without --resume the unfinished job is refused.
      ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
      TrackSource source(kNames, 40, 7);
      EXPECT_THROW(MatchImportJob(&db, pairs, {}).Run(source), std::runtime_error);
    }
    MatchImportOptions resume;
    resume.resume = true;
    ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
    TrackSource source(kNames, 40, 7);
    const auto stats = MatchImportJob(&db, pairs, resume).Run(source);
    EXPECT_EQ(stats.num_pairs_resumed, static_cast<size_t>(crash_at - 1));
    EXPECT_EQ(source.loads, static_cast<int>(pairs.size()) - (crash_at - 1));
    EXPECT_SAME_DUMP(CanonicalDump(db), expected);
  }
}

// The refinement moves keypoints, never ids or matches: the matches by index and every score
// are those of the unrefined job, and the keypoints come to their tracks' true positions
// (TrackSource's tracks are exact, so each keypoint's matches agree on one point; its images
// share no geometry, so the local maps mean nothing and only the robust weights keep them out).
TEST(MatchImportJob, RefinedKeypointsKeepTheMatchesAndMoveToTheirTracks) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  MatchImportOptions refine;
  refine.refine_keypoints = true;
  RunJob(dir.File("plain.db"), pairs);
  ColmapDatabase db(dir.File("refined.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  TrackSource source(kNames, 40, 7);
  const MatchImportStats stats = MatchImportJob(&db, pairs, refine).Run(source);
  ASSERT_TRUE(stats.refined);
  EXPECT_GT(stats.refinement.num_keypoints_observed, 100u);
  EXPECT_EQ(db.CountRows("cgmatch_track_observations"), 0u);
  ColmapDatabase plain(dir.File("plain.db"), ColmapDatabase::Mode::kOpenExisting);
  std::vector<double> before, after;
  for (const auto& image : db.ReadImages()) {
    const auto refined_kp = db.ReadKeypoints(image.image_id), plain_kp = plain.ReadKeypoints(image.image_id);
    ASSERT_EQ(refined_kp.size(), plain_kp.size());
    EXPECT_EQ(ReadKeypointScores(db, image.image_id), ReadKeypointScores(plain, image.image_id));
    auto nearest_track = [&](const Keypoint& k) {
      double best = 1e9;
      for (const auto& p : source.positions_[image.name]) {
        best = std::min<double>(best, std::hypot(HlocToColmap(p.x) - k.x, HlocToColmap(p.y) - k.y));
      }
      return best;
    };
    for (size_t k = 0; k < refined_kp.size(); ++k) {
      EXPECT_LE(std::hypot(refined_kp[k].x - plain_kp[k].x, refined_kp[k].y - plain_kp[k].y), 4.0 + 1e-4);
      before.push_back(nearest_track(plain_kp[k]));
      after.push_back(nearest_track(refined_kp[k]));
    }
    // export-hloc's keypoints are the database's.
    const auto hloc = ReadHlocKeypoints(db, image.image_id);
    ASSERT_EQ(hloc.size(), refined_kp.size());
    for (size_t k = 0; k < hloc.size(); ++k) EXPECT_EQ(HlocToColmap(hloc[k].x), refined_kp[k].x);
  }
  for (const auto& [a, b] : plain.ReadMatchedPairs()) {
    EXPECT_EQ(db.ReadMatches(a, b), plain.ReadMatches(a, b));
    EXPECT_EQ(ReadMatchScores(db, a, b), ReadMatchScores(plain, a, b));
  }
  std::sort(before.begin(), before.end());
  std::sort(after.begin(), after.end());
  EXPECT_GT(before[before.size() / 2], 0.3);
  EXPECT_LT(after[after.size() / 2], 0.01);
  // Every pair given the other way round (and in another order): image 1 of the pair list is
  // image 0 of the raw matches; the refined positions are the same up to the order of sums.
  std::vector<ImagePair> reversed;
  for (auto it = pairs.rbegin(); it != pairs.rend(); ++it) reversed.push_back({it->name1, it->name0});
  ColmapDatabase other(dir.File("reversed.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(other);
  TrackSource again(kNames, 40, 7);
  MatchImportJob(&other, reversed, refine).Run(again);
  for (const auto& image : db.ReadImages()) {
    const auto k = db.ReadKeypoints(image.image_id), r = other.ReadKeypoints(image.image_id);
    ASSERT_EQ(k.size(), r.size());
    for (size_t i = 0; i < k.size(); ++i) {
      EXPECT_NEAR(k[i].x, r[i].x, 1e-3);
      EXPECT_NEAR(k[i].y, r[i].y, 1e-3);
    }
  }
}

// Every track's raw match comes with a decoy (score 0.25) whose image-1 end is 1.5 px off:
// a wrong or imprecise match that the quantization keeps.
class DecoySource : public TrackSource {
 public:
  using TrackSource::TrackSource;
  std::vector<RawMatch> Load(const ImagePair& pair) override {
    std::vector<RawMatch> m = TrackSource::Load(pair);
    const size_t n = m.size();
    for (size_t k = 0; k < n; ++k) m.push_back({m[k].x0, m[k].y0, m[k].x1 + 1.5f, m[k].y1, 0.25f});
    return m;
  }
};

double MedianDistanceToTracks(const ColmapDatabase& db, const TrackSource& source) {
  std::vector<double> d;
  for (const auto& image : db.ReadImages()) {
    for (const auto& k : db.ReadKeypoints(image.image_id)) {
      double best = 1e9;
      for (const auto& p : source.positions_.at(image.name)) {
        best = std::min<double>(best, std::hypot(HlocToColmap(p.x) - k.x, HlocToColmap(p.y) - k.y));
      }
      d.push_back(best);
    }
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

TEST(MatchImportJob, RefinementTakesEvidenceOnlyFromTheRawMatchesTheFilterKeeps) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  auto run = [&](const std::string& name, const MatchImportOptions& options) {
    auto db = std::make_unique<ColmapDatabase>(dir.File(name), ColmapDatabase::Mode::kCreateIfMissing);
    AddImages(*db);
    DecoySource source(kNames, 40, 7);
    const MatchImportStats stats = MatchImportJob(db.get(), pairs, options).Run(source);
    return std::make_pair(std::move(db), stats);
  };
  MatchImportOptions all;
  all.refine_keypoints = true;
  MatchImportOptions filtered = all;
  size_t calls = 0;
  filtered.refinement.evidence = {"score>0.4", [&](const std::vector<RawMatch>& raw) {
                                    ++calls;
                                    std::vector<uint8_t> keep(raw.size());
                                    for (size_t i = 0; i < raw.size(); ++i) keep[i] = raw[i].score > 0.4f;
                                    return keep;
                                  }};
  const auto [plain_db, plain] = run("plain.db", {});
  const auto [all_db, with_all] = run("all.db", all);
  const auto [kept_db, with_kept] = run("kept.db", filtered);
  EXPECT_EQ(calls, pairs.size());
  EXPECT_EQ(with_all.num_raw_matches_kept_as_evidence, with_all.num_raw_matches_seen_as_evidence);
  EXPECT_EQ(with_kept.num_raw_matches_seen_as_evidence, with_all.num_raw_matches_seen_as_evidence);
  EXPECT_EQ(with_kept.num_raw_matches_kept_as_evidence * 2, with_kept.num_raw_matches_seen_as_evidence);
  // The decoys still count as matches: only where the keypoints lie changes.
  for (const auto& [a, b] : plain_db->ReadMatchedPairs()) {
    EXPECT_EQ(kept_db->ReadMatches(a, b), plain_db->ReadMatches(a, b));
    EXPECT_EQ(ReadMatchScores(*kept_db, a, b), ReadMatchScores(*plain_db, a, b));
  }
  // Every raw match as evidence puts the keypoints between the tracks and the decoys; the kept
  // ones put them on the tracks.
  EXPECT_GT(MedianDistanceToTracks(*all_db, DecoySource(kNames, 40, 7)), 0.2);
  EXPECT_LT(MedianDistanceToTracks(*kept_db, DecoySource(kNames, 40, 7)), 0.01);
  // Another filter is another job: resuming an interrupted one with it is refused.
  {
    ColmapDatabase db(dir.File("interrupted.db"), ColmapDatabase::Mode::kCreateIfMissing);
    AddImages(db);
    DecoySource crashing(kNames, 40, 7);
    crashing.fail_on = 3;
    EXPECT_THROW(MatchImportJob(&db, pairs, filtered).Run(crashing), std::runtime_error);
    MatchImportOptions resume = all;
    resume.resume = true;
    DecoySource source(kNames, 40, 7);
    try {
      MatchImportJob(&db, pairs, resume).Run(source);
      ADD_FAILURE() << "resumed with another evidence filter";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("other pairs or options"), std::string::npos) << e.what();
    }
  }
  // A filter must be described (it is part of the fingerprint) and flag every raw match.
  MatchImportOptions nameless = all;
  nameless.refinement.evidence.inliers = filtered.refinement.evidence.inliers;
  EXPECT_THROW(nameless.Check(), std::invalid_argument);
  MatchImportOptions short_mask = all;
  short_mask.refinement.evidence = {"short", [](const std::vector<RawMatch>&) { return std::vector<uint8_t>(1, 1); }};
  EXPECT_THROW(run("short.db", short_mask), std::logic_error);
}

TEST(MatchImportJob, RefinedJobResumesToTheUninterruptedResultAndRefinesOnce) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  MatchImportOptions refine;
  refine.refine_keypoints = true;
  const std::string expected = RunJob(dir.File("full.db"), pairs, refine);
  EXPECT_NE(expected, RunJob(dir.File("plain.db"), pairs));
  // Killed while loading pair 2 or pair 6, or after the last pair is written and before the
  // refinement's transaction (crash_at 7: the progress report of the 6th pair throws).
  for (int crash_at : {2, 6, 7}) {
    const std::string path = dir.File("crash" + std::to_string(crash_at) + ".db");
    {
      ColmapDatabase db(path, ColmapDatabase::Mode::kCreateIfMissing);
      AddImages(db);
      TrackSource source(kNames, 40, 7);
      source.fail_on = crash_at;
      const auto progress = [&](size_t done, size_t) {
        if (crash_at == 7 && done == pairs.size()) throw std::runtime_error("killed before the refinement");
      };
      EXPECT_THROW(MatchImportJob(&db, pairs, refine).Run(source, progress), std::runtime_error);
      // With 5 of the 6 pairs staged, the two complete images' pair is written.
      if (crash_at >= 6) EXPECT_GT(db.CountRows("cgmatch_track_observations"), 0u);
      if (crash_at == 7) EXPECT_EQ(db.CountRows("cgmatch_staged_matches"), 0u);
    }
    MatchImportOptions resume = refine;
    resume.resume = true;
    {
      // The refinement is part of the job: resuming without it is another job.
      MatchImportOptions unrefined;
      unrefined.resume = true;
      ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
      TrackSource source(kNames, 40, 7);
      EXPECT_THROW(MatchImportJob(&db, pairs, unrefined).Run(source), std::runtime_error);
    }
    ColmapDatabase db(path, ColmapDatabase::Mode::kOpenExisting);
    TrackSource source(kNames, 40, 7);
    EXPECT_TRUE(MatchImportJob(&db, pairs, resume).Run(source).refined);
    EXPECT_SAME_DUMP(CanonicalDump(db), expected);
    // A finished job resumed again: nothing pending, nothing refined twice.
    EXPECT_FALSE(MatchImportJob(&db, pairs, resume).Run(source).refined);
    EXPECT_SAME_DUMP(CanonicalDump(db), expected);
  }
}

TEST(MatchImportJob, ResumeRefusesOtherPairsOrOptions) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  RunJob(dir.File("db.db"), pairs);
  MatchImportOptions resume;
  resume.resume = true;
  resume.quantizer.cell_size = 16;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kOpenExisting);
  TrackSource source(kNames, 40, 7);
  EXPECT_THROW(MatchImportJob(&db, pairs, resume).Run(source), std::runtime_error);
}

// Keypoints and matches removed by another tool (COLMAP's database_cleaner) leave cgmatch's
// side rows behind; a new job must recompute the images, not take them as final.
TEST(MatchImportJob, KeypointsRemovedByAnotherToolAreRecomputed) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  const std::string expected = RunJob(dir.File("db.db"), pairs);
  {
    ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kOpenExisting);
    db.connection().Execute("DELETE FROM keypoints; DELETE FROM matches; DELETE FROM two_view_geometries;");
  }
  EXPECT_SAME_DUMP(RunJob(dir.File("db.db"), pairs), expected);
}

// --resume after a finished job with other pairs or options is a new job, so a retry loop
// with --resume on a new set of images finishes.
TEST(MatchImportJob, ResumeAfterAFinishedJobWithOtherPairsStartsTheNewOne) {
  TempDir dir;
  RunJob(dir.File("db.db"), {{"a.png", "b.png"}});
  MatchImportOptions resume;
  resume.resume = true;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kOpenExisting);
  TrackSource source(kNames, 40, 7);
  const auto stats = MatchImportJob(&db, {{"c.png", "d.png"}}, resume).Run(source);
  EXPECT_EQ(stats.num_pairs_resumed, 0u);
  EXPECT_GT(db.NumKeypoints(db.FindImage("c.png")->image_id), 30u);
  EXPECT_GT(db.NumKeypoints(db.FindImage("a.png")->image_id), 30u);  // The earlier job's images stay.
}

TEST(MatchImportJob, RefusesImagesWithKeypointsUnlessOverwrite) {
  TempDir dir;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  const image_t a = db.FindImage("a.png")->image_id;
  db.WriteKeypoints(a, {{1, 1}, {2, 2}});  // From "another extractor".
  TrackSource source(kNames, 40, 7);
  try {
    MatchImportJob(&db, {{"a.png", "b.png"}}, {}).Run(source);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("image 'a.png' already has keypoints"), std::string::npos) << e.what();
  }
  EXPECT_EQ(db.NumKeypoints(a), 2u);  // Nothing was touched.
  MatchImportOptions overwrite;
  overwrite.overwrite = true;
  MatchImportJob(&db, {{"a.png", "b.png"}}, overwrite).Run(source);
  EXPECT_GT(db.NumKeypoints(a), 30u);
}

TEST(MatchImportJob, FailedPairsStopOrAreSkippedByOption) {
  TempDir dir;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  TrackSource source(kNames, 40, 7);
  source.broken.insert("b.pngc.png");
  const std::vector<ImagePair> pairs = {{"a.png", "b.png"}, {"b.png", "c.png"}, {"c.png", "d.png"}};
  EXPECT_THROW(MatchImportJob(&db, pairs, {}).Run(source), PairSourceError);
  MatchImportOptions skip;
  skip.skip_failed_pairs = true;
  skip.overwrite = true;
  std::vector<std::string> warnings;
  const auto stats = MatchImportJob(&db, pairs, skip).Run(source, {}, [&](const std::string& w) { warnings.push_back(w); });
  EXPECT_EQ(stats.num_pairs_failed, 1u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("broken pair b.png"), std::string::npos);
  EXPECT_EQ(db.ReadMatchedPairs().size(), 2u);
}

// Exhaustive matching of a real collection has pairs without a single match (sky,
// unrelated views): they are recorded like COLMAP records them, with zero matches.
class EmptyForSource : public TrackSource {
 public:
  using TrackSource::TrackSource;
  std::vector<RawMatch> Load(const ImagePair& pair) override {
    if (empty.count(pair.name0) || empty.count(pair.name1)) return {};
    return TrackSource::Load(pair);
  }
  std::set<std::string> empty;
};

TEST(MatchImportJob, PairsWithoutMatchesAreRecordedWithZeroMatches) {
  TempDir dir;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  EmptyForSource source(kNames, 40, 7);
  source.empty = {"d.png"};
  const auto pairs = ExhaustivePairs(kNames);
  const auto stats = MatchImportJob(&db, pairs, {}).Run(source);
  EXPECT_EQ(stats.num_pairs, pairs.size());
  EXPECT_EQ(stats.num_pairs_failed, 0u);
  EXPECT_EQ(db.ReadMatchedPairs().size(), pairs.size());
  const image_t a = db.FindImage("a.png")->image_id, d = db.FindImage("d.png")->image_id;
  ASSERT_TRUE(db.ExistsMatches(a, d));
  EXPECT_TRUE(db.ReadMatches(a, d).empty());
  EXPECT_TRUE(ReadMatchScores(db, a, d).empty());
  ASSERT_TRUE(db.ExistsKeypoints(d));
  EXPECT_EQ(db.NumKeypoints(d), 0u);
  EXPECT_GT(db.ReadMatches(a, db.FindImage("b.png")->image_id).size(), 30u);
  EXPECT_EQ(db.CountRows("cgmatch_staged_matches"), 0u);
  EXPECT_EQ(db.connection().IntegrityCheck(), "ok");
}

TEST(MatchImportJob, ResumeOfAJobNeverRegisteredStartsIt) {
  TempDir dir;
  const auto pairs = ExhaustivePairs(kNames);
  const std::string expected = RunJob(dir.File("full.db"), pairs);
  MatchImportOptions resume;
  resume.resume = true;
  EXPECT_SAME_DUMP(RunJob(dir.File("fresh.db"), pairs, resume), expected);
  // And a second --resume of the now complete job changes nothing.
  EXPECT_SAME_DUMP(RunJob(dir.File("fresh.db"), pairs, resume), expected);
}

class OutsideSource : public MatchSource {
 public:
  std::vector<RawMatch> Load(const ImagePair&) override { return {{10, 10, 250, 10, 1}}; }
};

TEST(MatchImportJob, RejectsMatchesOutsideTheImage) {
  TempDir dir;
  ColmapDatabase db(dir.File("db.db"), ColmapDatabase::Mode::kCreateIfMissing);
  AddImages(db);
  OutsideSource source;
  try {
    MatchImportJob(&db, {{"a.png", "b.png"}}, {}).Run(source);
    FAIL();
  } catch (const PairSourceError& e) {
    EXPECT_NE(std::string(e.what()).find("pair 'a.png b.png', match 0"), std::string::npos) << e.what();
  }
}

TEST(MatchImportJob, LocalizationModeKeepsQueriesExactAndSnapsToFixedKeypoints) {
  TempDir dir;
  for (const bool refine : {false, true}) {
    ColmapDatabase db(dir.File(refine ? "refined.db" : "db.db"), ColmapDatabase::Mode::kCreateIfMissing);
    AddImages(db);
    TrackSource source(kNames, 40, 7);
    MatchImportJob(&db, {{"a.png", "b.png"}}, {}).Run(source);
    const image_t a = db.FindImage("a.png")->image_id, c = db.FindImage("c.png")->image_id;
    const auto map_keypoints = db.ReadKeypoints(a);
    MatchImportOptions loc;
    loc.fixed_images = {"a.png"};
    loc.raw_images = {"c.png"};
    // Neither a fixed nor a raw image moves: the refinement has no evidence for them.
    loc.refine_keypoints = refine;
    MatchImportJob(&db, {{"c.png", "a.png"}}, loc).Run(source);
    const auto after = db.ReadKeypoints(a);
    ASSERT_EQ(after.size(), map_keypoints.size());  // The map is untouched.
    for (size_t i = 0; i < after.size(); ++i) EXPECT_EQ(after[i].x, map_keypoints[i].x);
    const auto query = db.ReadKeypoints(c);
    EXPECT_EQ(query.size(), 40u);  // One exact keypoint per match.
    const auto matches = db.ReadMatches(c, a);
    EXPECT_GT(matches.size(), 30u);
    for (const auto& m : matches) {
      bool exact = false;
      // The source's positions are hloc's convention, the database COLMAP's.
      for (const auto& p : source.positions_["c.png"]) {
        exact |= (p.x + 0.5f == query[m.idx1].x && p.y + 0.5f == query[m.idx1].y);
      }
      EXPECT_TRUE(exact);
    }
  }
}

}  // namespace
}  // namespace cgmatch
