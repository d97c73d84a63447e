#include "db_io/keypoint_refinement.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace cgmatch {
namespace {

// Images of one plane related by affine maps: image i sees plane point u at A_i u + t_i.
// Every pair's raw matches are its own random plane points, as a semi-dense matcher's are
// (the points of one pair are not those of another), so the ends that fall into one cell
// of an image come from different pairs and different points.
struct PlaneImages {
  struct Map {
    double a, b, c, d, tx, ty;
  };
  std::vector<Map> maps;
  void Project(size_t i, double u, double v, float* x, float* y) const {
    const Map& m = maps[i];
    *x = static_cast<float>(m.a * u + m.b * v + m.tx);
    *y = static_cast<float>(m.c * u + m.d * v + m.ty);
  }
  void Unproject(size_t i, double x, double y, double* u, double* v) const {
    const Map& m = maps[i];
    const double det = m.a * m.d - m.b * m.c, dx = x - m.tx, dy = y - m.ty;
    *u = (m.d * dx - m.b * dy) / det;
    *v = (-m.c * dx + m.a * dy) / det;
  }
};

PlaneImages ThreeViews() {
  PlaneImages images;
  images.maps.push_back({1, 0, 0, 1, 0, 0});
  // A 1.3x zoom with a 10 degree rotation, and a 0.8x view with shear.
  const double c = std::cos(0.17), s = std::sin(0.17);
  images.maps.push_back({1.3 * c, -1.3 * s, 1.3 * s, 1.3 * c, 20, -15});
  images.maps.push_back({0.8, 0.1, -0.05, 0.85, 30, 25});
  return images;
}

struct Quantized {
  std::vector<std::vector<ScoredKeypoint>> keypoints;
  // Per pair (i, j): its raw matches, assignment and written matches.
  struct Pair {
    size_t i, j;
    std::vector<RawMatch> raw;
    AssignedEnds ends;
    AssignedMatches matches;
  };
  std::vector<Pair> pairs;
};

// outlier_ratio: that fraction of each pair's matches join random points of the two images.
Quantized QuantizeViews(const PlaneImages& images, double noise_px, unsigned seed, double outlier_ratio = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> plane(40, 160), unit(0, 1);
  std::normal_distribution<double> noise(0, noise_px);
  Quantized q;
  for (size_t i = 0; i < images.maps.size(); ++i) {
    for (size_t j = i + 1; j < images.maps.size(); ++j) {
      Quantized::Pair p{i, j, {}, {}, {}};
      for (int n = 0; n < 600; ++n) {
        const double u = plane(rng), v = plane(rng);
        RawMatch m;
        images.Project(i, u, v, &m.x0, &m.y0);
        if (unit(rng) < outlier_ratio) {
          images.Project(j, plane(rng), plane(rng), &m.x1, &m.y1);
        } else {
          images.Project(j, u, v, &m.x1, &m.y1);
        }
        m.x1 += static_cast<float>(noise(rng));
        m.y1 += static_cast<float>(noise(rng));
        m.score = 0.5f + 0.5f * static_cast<float>(n % 2);
        p.raw.push_back(m);
      }
      q.pairs.push_back(std::move(p));
    }
  }
  QuantizerOptions options;
  for (size_t i = 0; i < images.maps.size(); ++i) {
    HlocKeypointBinner binner(options, false);
    for (const auto& p : q.pairs) {
      for (const auto& m : p.raw) {
        if (p.i == i) binner.Add(m.x0, m.y0, m.score);
        if (p.j == i) binner.Add(m.x1, m.y1, m.score);
      }
    }
    q.keypoints.push_back(binner.Finalize());
  }
  for (auto& p : q.pairs) {
    const HlocKeypointAssigner a0(q.keypoints[p.i], options.max_error), a1(q.keypoints[p.j], options.max_error);
    p.matches = AssignMatches(p.raw, a0, a1, QuantizationRule::kHloc, &p.ends);
  }
  return q;
}

// How far keypoint j of a written match is from where keypoint i's point lies in image j
// (px): zero when both keypoints are views of one plane point. The median over the written
// matches (wrong matches are far whatever the keypoints do).
double TrackError(const PlaneImages& images, const Quantized& q, const std::map<image_t, std::vector<Keypoint>>& kp) {
  std::vector<double> errors;
  for (const auto& p : q.pairs) {
    for (const auto& m : p.matches.matches) {
      const Keypoint& k0 = kp.at(static_cast<image_t>(p.i + 1))[m.idx1];
      const Keypoint& k1 = kp.at(static_cast<image_t>(p.j + 1))[m.idx2];
      double u, v;
      images.Unproject(p.i, k0.x, k0.y, &u, &v);
      float x, y;
      images.Project(p.j, u, v, &x, &y);
      errors.push_back(std::hypot(x - k1.x, y - k1.y));
    }
  }
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
  return errors[errors.size() / 2];
}

struct Refined {
  KeypointRefinementStats stats;
  std::map<image_t, std::vector<Keypoint>> keypoints, original;
};

Refined Refine(const Quantized& q, const KeypointRefinementOptions& options) {
  Refined r;
  for (size_t i = 0; i < q.keypoints.size(); ++i) {
    for (const auto& k : q.keypoints[i]) r.keypoints[static_cast<image_t>(i + 1)].push_back({k.x, k.y});
  }
  r.original = r.keypoints;
  std::vector<std::vector<TrackObservation>> observations;
  for (const auto& p : q.pairs) {
    observations.push_back(TrackObservationsOf(p.raw, p.ends.ids0, p.ends.ids1, p.matches.matches, options));
  }
  int scans = 0;
  const ObservationScan scan = [&](const std::function<void(const PairObservations&)>& visit) {
    ++scans;
    for (size_t n = 0; n < q.pairs.size(); ++n) {
      visit({static_cast<image_t>(q.pairs[n].i + 1), static_cast<image_t>(q.pairs[n].j + 1), &observations[n]});
    }
  };
  r.stats = RefineKeypoints(r.keypoints, scan, 4.0, options);
  EXPECT_EQ(scans, options.iterations + 3);
  return r;
}

TEST(KeypointRefinement, ObservationsAverageTheirRawMatchesAndFitTheLocalMap) {
  const PlaneImages images = ThreeViews();
  const Quantized q = QuantizeViews(images, 0.0, 3);
  const auto& p = q.pairs[0];  // Views 0 and 1: J is the 1.3x rotation.
  const auto observations = TrackObservationsOf(p.raw, p.ends.ids0, p.ends.ids1, p.matches.matches, {});
  ASSERT_EQ(observations.size(), p.matches.matches.size());
  const auto& m = images.maps[1];
  for (const auto& o : observations) {
    EXPECT_NEAR(o.j00, m.a, 1e-3);
    EXPECT_NEAR(o.j01, m.b, 1e-3);
    EXPECT_NEAR(o.j10, m.c, 1e-3);
    EXPECT_NEAR(o.j11, m.d, 1e-3);
    // The means of exact matches are themselves a match.
    float x, y;
    double u, v;
    images.Unproject(0, o.x0, o.y0, &u, &v);
    images.Project(1, u, v, &x, &y);
    EXPECT_NEAR(x, o.x1, 1e-3);
    EXPECT_NEAR(y, o.y1, 1e-3);
    EXPECT_GT(o.weight, 0);
  }
}

TEST(KeypointRefinement, TracksBecomeConsistentWithinTheAssignmentRadius) {
  const PlaneImages images = ThreeViews();
  // Without wrong matches, and with a fifth of each pair's matches joining random points.
  for (const double outlier_ratio : {0.0, 0.2}) {
    SCOPED_TRACE(outlier_ratio);
    const Quantized q = QuantizeViews(images, 0.1, 5, outlier_ratio);
    KeypointRefinementOptions mean_only;
    mean_only.iterations = 0;
    const Refined mean = Refine(q, mean_only);
    const Refined tracks = Refine(q, {});
    const double quantized = TrackError(images, q, mean.original);
    const double by_mean = TrackError(images, q, mean.keypoints);
    const double by_tracks = TrackError(images, q, tracks.keypoints);
    // hloc's 4 px lattice, seen through the 1.3x zoom, leaves 2.5-3.3 px (median); the mean of a
    // cell's ends (different points of different pairs) removes most of it; making the tracks
    // agree through the local maps removes most of the rest, and the robust weights keep the
    // wrong matches from undoing it (0.13 px without them, 0.67 px with them).
    EXPECT_GT(quantized, 2.0);
    EXPECT_LT(by_mean, 0.6 * quantized);
    EXPECT_LT(by_tracks, 0.6 * by_mean);
    EXPECT_LT(by_tracks, 0.8);
    // The stats measure agreement through the observations.
    EXPECT_NEAR(tracks.stats.median_disagreement_before_px, mean.stats.median_disagreement_before_px, 1e-9);
    EXPECT_LT(tracks.stats.median_disagreement_after_px, 0.5 * tracks.stats.median_disagreement_before_px);
    EXPECT_GT(tracks.stats.num_keypoints_observed, 100u);
    EXPECT_GT(tracks.stats.mean_shift_px, 0.3);
    for (const auto& [image_id, points] : tracks.keypoints) {
      const auto& from = tracks.original.at(image_id);
      ASSERT_EQ(points.size(), from.size());
      for (size_t k = 0; k < points.size(); ++k) {
        EXPECT_LE(std::hypot(points[k].x - from[k].x, points[k].y - from[k].y), 4.0 + 1e-4);
      }
    }
  }
}

TEST(KeypointRefinement, KeypointsWithoutObservationsStayAndBadIndicesAreRefused) {
  std::map<image_t, std::vector<Keypoint>> keypoints = {{1, {{10, 10}, {20, 20}}}, {2, {{12, 11}}}};
  std::vector<TrackObservation> observations(1);
  observations[0].keypoint0 = 1;
  observations[0].keypoint1 = 0;
  observations[0].x0 = 21;
  observations[0].y0 = 19;
  observations[0].x1 = 13;
  observations[0].y1 = 10;
  observations[0].weight = 1;
  observations[0].j00 = observations[0].j11 = 1;
  const ObservationScan scan = [&](const std::function<void(const PairObservations&)>& visit) {
    visit({1, 2, &observations});
  };
  const auto stats = RefineKeypoints(keypoints, scan, 4.0, {});
  EXPECT_EQ(stats.num_keypoints, 3u);
  EXPECT_EQ(stats.num_keypoints_observed, 2u);
  EXPECT_FLOAT_EQ(keypoints.at(1)[0].x, 10);
  EXPECT_FLOAT_EQ(keypoints.at(1)[0].y, 10);
  // One observation with J = I: both ends land on it exactly.
  EXPECT_NEAR(keypoints.at(1)[1].x, 21, 1e-5);
  EXPECT_NEAR(keypoints.at(2)[0].y, 10, 1e-5);
  // A shift beyond max_shift is cut to it, in the direction of the observation.
  auto far = keypoints;
  far.at(1)[1] = {10, 19};
  RefineKeypoints(far, scan, 4.0, {});
  EXPECT_NEAR(far.at(1)[1].x, 14, 1e-4);
  EXPECT_NEAR(far.at(1)[1].y, 19, 1e-4);
  observations[0].keypoint1 = 5;
  EXPECT_THROW(RefineKeypoints(keypoints, scan, 4.0, {}), std::runtime_error);
}

}  // namespace
}  // namespace cgmatch
