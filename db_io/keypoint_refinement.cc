#include "db_io/keypoint_refinement.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace cgmatch {
namespace {

// The neighbourhood must spread at least this much (px^2, the smaller variance) in image 0:
// matches along one edge give a map that is only known along it.
constexpr double kMinSpread = 1.0;
// A local map must neither fold nor change area by more than this factor.
constexpr double kMaxAreaChange = 64.0;
// The refit keeps the raw matches within at least this distance (px) of the first fit:
// semi-dense matches carry outliers and, at depth edges, a second surface.
constexpr double kRefitInlier = 2.0;

struct Affine2 {
  double a[2][2] = {{0, 0}, {0, 0}};  // Unknown.
};

// Weighted least-squares affine map of the raw matches around (cx, cy), centred there:
// [x1 y1] = A [x0 - cx, y0 - cy] + t. Returns false when the neighbourhood does not determine
// it (fewer than 3 points, too little spread, a map that folds or changes area too much).
bool FitAffine(const std::vector<RawMatch>& raw, const std::vector<uint32_t>& neighbours, double cx, double cy,
               const std::vector<double>& weights, Affine2* out) {
  // Normal equations of [dx dy 1] -> x1 and -> y1 share the 3x3 matrix.
  double m[3][3] = {}, bx[3] = {}, by[3] = {};
  size_t used = 0;
  for (size_t n = 0; n < neighbours.size(); ++n) {
    const double w = weights[n];
    if (w <= 0) continue;
    const RawMatch& r = raw[neighbours[n]];
    const double v[3] = {r.x0 - cx, r.y0 - cy, 1.0};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += w * v[i] * v[j];
      bx[i] += w * v[i] * r.x1;
      by[i] += w * v[i] * r.y1;
    }
    ++used;
  }
  if (used < 3) return false;
  const double total = m[2][2];
  {
    // The smaller eigenvalue of the weighted covariance of the points in image 0.
    const double mx = m[0][2] / total, my = m[1][2] / total;
    const double sxx = m[0][0] / total - mx * mx, syy = m[1][1] / total - my * my, sxy = m[0][1] / total - mx * my;
    const double half_trace = 0.5 * (sxx + syy);
    const double smaller = half_trace - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
    if (!(smaller >= kMinSpread)) return false;
  }
  const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                     m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                     m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  if (!(det > 0)) return false;
  double inv[3][3];
  inv[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) / det;
  inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det;
  inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det;
  inv[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) / det;
  inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det;
  inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det;
  Affine2 a;
  for (int j = 0; j < 2; ++j) {
    a.a[0][j] = inv[j][0] * bx[0] + inv[j][1] * bx[1] + inv[j][2] * bx[2];
    a.a[1][j] = inv[j][0] * by[0] + inv[j][1] * by[1] + inv[j][2] * by[2];
  }
  const double jdet = a.a[0][0] * a.a[1][1] - a.a[0][1] * a.a[1][0];
  if (!(jdet > 1.0 / kMaxAreaChange && jdet < kMaxAreaChange)) return false;
  *out = a;
  return true;
}

// Residual of raw match r under the affine map fitted around (cx, cy), through (px1, py1).
double AffineResidual(const RawMatch& r, const Affine2& a, double cx, double cy, double px1, double py1) {
  const double dx = r.x0 - cx, dy = r.y0 - cy;
  const double ex = px1 + a.a[0][0] * dx + a.a[0][1] * dy - r.x1;
  const double ey = py1 + a.a[1][0] * dx + a.a[1][1] * dy - r.y1;
  return std::hypot(ex, ey);
}

// The pair's raw matches bucketed in image 0 on a grid of about four matches per cell, for
// nearest-neighbour queries: the matches' spacing follows the resolution the network ran at
// (8 px at 640x480, 24 px on a 3072 px image matched at 1024), so neighbourhoods are counted,
// not measured in pixels.
class RawMatchGrid {
 public:
  explicit RawMatchGrid(const std::vector<RawMatch>& raw) : raw_(raw) {
    if (raw.empty()) return;
    double x0 = raw[0].x0, x1 = x0, y0 = raw[0].y0, y1 = y0;
    for (const auto& m : raw) {
      x0 = std::min<double>(x0, m.x0);
      x1 = std::max<double>(x1, m.x0);
      y0 = std::min<double>(y0, m.y0);
      y1 = std::max<double>(y1, m.y0);
    }
    cell_ = std::max(1.0, 2.0 * std::sqrt((x1 - x0 + 1) * (y1 - y0 + 1) / static_cast<double>(raw.size())));
    for (size_t i = 0; i < raw.size(); ++i) buckets_[Key(raw[i].x0, raw[i].y0)].push_back(static_cast<uint32_t>(i));
  }
  // The k raw matches nearest to (x, y) in image 0 (fewer when the pair has fewer).
  std::vector<uint32_t> Nearest(double x, double y, size_t k) const {
    std::vector<uint32_t> found;
    const int64_t bx = Cell(x), by = Cell(y);
    // Ring r holds the cells at Chebyshev distance r; once k are found, one more ring makes
    // sure that nothing nearer lies outside the rings searched.
    int extra = -1;
    for (int64_t r = 0; r <= kMaxRings && extra != 0; ++r) {
      for (int64_t gy = by - r; gy <= by + r; ++gy) {
        for (int64_t gx = bx - r; gx <= bx + r; ++gx) {
          if (std::max(std::abs(gx - bx), std::abs(gy - by)) != r) continue;
          const auto it = buckets_.find(Pack(gx, gy));
          if (it != buckets_.end()) found.insert(found.end(), it->second.begin(), it->second.end());
        }
      }
      if (extra > 0) --extra;
      if (extra < 0 && found.size() >= k) extra = 1;
    }
    auto distance = [&](uint32_t i) { return std::hypot(raw_[i].x0 - x, raw_[i].y0 - y); };
    if (found.size() > k) {
      const auto nearer = [&](uint32_t a, uint32_t b) {
        const double da = distance(a), db = distance(b);
        return da < db || (da == db && a < b);
      };
      std::nth_element(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(k), found.end(), nearer);
      found.resize(k);
    }
    return found;
  }

 private:
  static constexpr int64_t kMaxRings = 16;
  int64_t Cell(double v) const { return static_cast<int64_t>(std::floor(v / cell_)); }
  static uint64_t Pack(int64_t gx, int64_t gy) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(gx)) << 32) | static_cast<uint32_t>(gy);
  }
  uint64_t Key(double x, double y) const { return Pack(Cell(x), Cell(y)); }
  const std::vector<RawMatch>& raw_;
  double cell_ = 1;
  std::unordered_map<uint64_t, std::vector<uint32_t>> buckets_;
};

// The local map around an observation: a score-weighted fit on its nearest raw matches, then
// a refit on those within max(kRefitInlier, 3 x the median residual) of the first fit; unknown
// (0) when either fit fails.
Affine2 LocalAffine(const std::vector<RawMatch>& raw, const RawMatchGrid& grid, const TrackObservation& o,
                    size_t neighbours) {
  const std::vector<uint32_t> near = grid.Nearest(o.x0, o.y0, neighbours);
  std::vector<double> weights(near.size());
  for (size_t n = 0; n < near.size(); ++n) weights[n] = std::max(raw[near[n]].score, 1e-6f);
  Affine2 a;
  if (!FitAffine(raw, near, o.x0, o.y0, weights, &a)) return Affine2{};
  // The fit's translation at the centre, for the residuals.
  double tx = 0, ty = 0, total = 0;
  for (size_t n = 0; n < near.size(); ++n) {
    const RawMatch& r = raw[near[n]];
    const double dx = r.x0 - o.x0, dy = r.y0 - o.y0;
    tx += weights[n] * (r.x1 - a.a[0][0] * dx - a.a[0][1] * dy);
    ty += weights[n] * (r.y1 - a.a[1][0] * dx - a.a[1][1] * dy);
    total += weights[n];
  }
  tx /= total;
  ty /= total;
  std::vector<double> residuals(near.size());
  for (size_t n = 0; n < near.size(); ++n) residuals[n] = AffineResidual(raw[near[n]], a, o.x0, o.y0, tx, ty);
  std::vector<double> sorted = residuals;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
  const double inlier = std::max(kRefitInlier, 3.0 * sorted[sorted.size() / 2]);
  for (size_t n = 0; n < near.size(); ++n) {
    if (!(residuals[n] <= inlier)) weights[n] = 0;
  }
  Affine2 refit;
  return FitAffine(raw, near, o.x0, o.y0, weights, &refit) ? refit : Affine2{};
}

}  // namespace

void KeypointRefinementOptions::Check() const {
  if (iterations < 0) throw std::invalid_argument("refinement iterations must be >= 0");
  if (!(prior_weight > 0)) throw std::invalid_argument("refinement prior weight must be > 0");
  if (local_neighbours < 3) throw std::invalid_argument("refinement local neighbours must be >= 3");
  if (!(robust_scale > 0)) throw std::invalid_argument("refinement robust scale must be > 0");
  if (evidence.inliers && evidence.description.empty()) {
    throw std::invalid_argument("refinement evidence filter needs a description (it is part of the job's fingerprint)");
  }
}

size_t KeepEvidence(const EvidenceFilter& filter, std::vector<RawMatch>* raw, std::vector<int64_t>* ids0,
                    std::vector<int64_t>* ids1) {
  if (!filter.inliers) return raw->size();
  const std::vector<uint8_t> keep = filter.inliers(*raw);
  if (keep.size() != raw->size()) {
    throw std::logic_error("evidence filter '" + filter.description + "' gave " + std::to_string(keep.size()) +
                           " flags for " + std::to_string(raw->size()) + " raw matches");
  }
  size_t kept = 0;
  for (size_t i = 0; i < keep.size(); ++i) {
    if (!keep[i]) continue;
    (*raw)[kept] = (*raw)[i];
    (*ids0)[kept] = (*ids0)[i];
    (*ids1)[kept] = (*ids1)[i];
    ++kept;
  }
  raw->resize(kept);
  ids0->resize(kept);
  ids1->resize(kept);
  return kept;
}

std::vector<TrackObservation> TrackObservationsOf(const std::vector<RawMatch>& raw, const std::vector<int64_t>& ids0,
                                                  const std::vector<int64_t>& ids1,
                                                  const std::vector<FeatureMatch>& matches,
                                                  const KeypointRefinementOptions& options) {
  std::unordered_map<uint64_t, size_t> written;
  for (size_t m = 0; m < matches.size(); ++m) {
    written[(static_cast<uint64_t>(matches[m].idx1) << 32) | matches[m].idx2] = m;
  }
  std::vector<double> sx0(matches.size()), sy0(matches.size()), sx1(matches.size()), sy1(matches.size()),
      sw(matches.size());
  for (size_t i = 0; i < raw.size(); ++i) {
    if (ids0[i] < 0 || ids1[i] < 0) continue;
    const auto it = written.find((static_cast<uint64_t>(ids0[i]) << 32) | static_cast<uint64_t>(ids1[i]));
    if (it == written.end()) continue;
    const size_t m = it->second;
    // A zero score still says where the point is.
    const double w = std::max(raw[i].score, 1e-6f);
    sx0[m] += w * raw[i].x0;
    sy0[m] += w * raw[i].y0;
    sx1[m] += w * raw[i].x1;
    sy1[m] += w * raw[i].y1;
    sw[m] += w;
  }
  const RawMatchGrid grid(raw);
  std::vector<TrackObservation> kept;
  kept.reserve(matches.size());
  for (size_t m = 0; m < matches.size(); ++m) {
    if (!(sw[m] > 0)) continue;
    TrackObservation o;
    o.keypoint0 = matches[m].idx1;
    o.keypoint1 = matches[m].idx2;
    o.x0 = static_cast<float>(sx0[m] / sw[m]);
    o.y0 = static_cast<float>(sy0[m] / sw[m]);
    o.x1 = static_cast<float>(sx1[m] / sw[m]);
    o.y1 = static_cast<float>(sy1[m] / sw[m]);
    o.weight = static_cast<float>(sw[m]);
    const Affine2 a = LocalAffine(raw, grid, o, static_cast<size_t>(options.local_neighbours));
    o.j00 = static_cast<float>(a.a[0][0]);
    o.j01 = static_cast<float>(a.a[0][1]);
    o.j10 = static_cast<float>(a.a[1][0]);
    o.j11 = static_cast<float>(a.a[1][1]);
    kept.push_back(o);
  }
  return kept;
}

namespace {

struct PointSums {
  double wx = 0, wy = 0, w = 0;
  void Add(double weight, double x, double y) {
    wx += weight * x;
    wy += weight * y;
    w += weight;
  }
};

// Where x0 in image 0 maps in image 1 through an observation, and back.
void Forward(const TrackObservation& o, double x0, double y0, double* x1, double* y1) {
  const double dx = x0 - o.x0, dy = y0 - o.y0;
  *x1 = o.x1 + o.j00 * dx + o.j01 * dy;
  *y1 = o.y1 + o.j10 * dx + o.j11 * dy;
}

// Cauchy weight of a prediction that lands (dx, dy) from the keypoint's current estimate: an
// outlier match (or a track that forks to another point) must not drag its keypoints.
double Robust(double dx, double dy, double scale) { return 1.0 / (1.0 + (dx * dx + dy * dy) / (scale * scale)); }

void Backward(const TrackObservation& o, double x1, double y1, double* x0, double* y0) {
  const double det = static_cast<double>(o.j00) * o.j11 - static_cast<double>(o.j01) * o.j10;
  if (det == 0) {  // No local map: the observation says where its end is, nothing more.
    *x0 = o.x0;
    *y0 = o.y0;
    return;
  }
  const double dx = x1 - o.x1, dy = y1 - o.y1;
  *x0 = o.x0 + (o.j11 * dx - o.j01 * dy) / det;
  *y0 = o.y0 + (-o.j10 * dx + o.j00 * dy) / det;
}

}  // namespace

KeypointRefinementStats RefineKeypoints(std::map<image_t, std::vector<Keypoint>>& keypoints,
                                        const ObservationScan& scan, double max_shift,
                                        const KeypointRefinementOptions& options) {
  options.Check();
  KeypointRefinementStats stats;
  std::map<image_t, std::vector<PointSums>> prior;
  for (const auto& [image_id, points] : keypoints) {
    prior[image_id].resize(points.size());
    stats.num_keypoints += points.size();
  }
  auto checked = [&](std::map<image_t, std::vector<PointSums>>& sums, image_t image_id, uint32_t index) -> PointSums& {
    auto it = sums.find(image_id);
    if (it == sums.end() || index >= it->second.size()) {
      throw std::runtime_error("track observation names keypoint " + std::to_string(index) + " of image " +
                               std::to_string(image_id) + ", which is not among the refined keypoints");
    }
    return it->second[index];
  };
  scan([&](const PairObservations& pair) {
    for (const TrackObservation& o : *pair.observations) {
      checked(prior, pair.image_id0, o.keypoint0).Add(o.weight, o.x0, o.y0);
      checked(prior, pair.image_id1, o.keypoint1).Add(o.weight, o.x1, o.y1);
    }
  });
  const std::map<image_t, std::vector<Keypoint>> original = keypoints;
  auto clamp = [&](image_t image_id, size_t k, double x, double y) {
    const Keypoint& from = original.at(image_id)[k];
    const double dx = x - from.x, dy = y - from.y, d = std::hypot(dx, dy);
    if (!std::isfinite(d)) return from;  // A corrupt observation moves nothing.
    const double s = d > max_shift ? max_shift / d : 1.0;
    return Keypoint{static_cast<float>(from.x + s * dx), static_cast<float>(from.y + s * dy)};
  };
  // The median over observations, from a histogram of 0.01 px bins (memory independent of the
  // job): wrong matches that survived quantization dominate any mean.
  auto disagreement = [&]() {
    constexpr double kBin = 0.01;
    std::vector<size_t> histogram(2001, 0);
    size_t count = 0;
    scan([&](const PairObservations& pair) {
      const auto& p0 = keypoints.at(pair.image_id0);
      const auto& p1 = keypoints.at(pair.image_id1);
      for (const TrackObservation& o : *pair.observations) {
        double x1, y1;
        Forward(o, p0[o.keypoint0].x, p0[o.keypoint0].y, &x1, &y1);
        const double e = std::hypot(x1 - p1[o.keypoint1].x, y1 - p1[o.keypoint1].y);
        if (!std::isfinite(e)) continue;
        ++histogram[std::min(histogram.size() - 1, static_cast<size_t>(e / kBin))];
        ++count;
      }
    });
    size_t seen = 0;
    for (size_t b = 0; b < histogram.size(); ++b) {
      seen += histogram[b];
      if (2 * seen >= count && count > 0) return (static_cast<double>(b) + 0.5) * kBin;
    }
    return 0.0;
  };
  // Before: the quantizer's positions.
  stats.median_disagreement_before_px = disagreement();
  // Every keypoint with evidence to the weighted mean of its sums, clipped.
  auto move_to = [&](const std::map<image_t, std::vector<PointSums>>& sums_of) {
    for (auto& [image_id, points] : keypoints) {
      const auto& sums = sums_of.at(image_id);
      for (size_t k = 0; k < points.size(); ++k) {
        if (sums[k].w > 0) points[k] = clamp(image_id, k, sums[k].wx / sums[k].w, sums[k].wy / sums[k].w);
      }
    }
  };
  move_to(prior);
  for (int iteration = 0; iteration < options.iterations; ++iteration) {
    std::map<image_t, std::vector<PointSums>> next;
    for (const auto& [image_id, sums] : prior) {
      auto& n = next[image_id];
      n.resize(sums.size());
      for (size_t k = 0; k < sums.size(); ++k) {
        // The prior counts as prior_weight times the keypoint's own observations.
        if (sums[k].w > 0) n[k].Add(options.prior_weight * sums[k].w, sums[k].wx / sums[k].w, sums[k].wy / sums[k].w);
      }
    }
    scan([&](const PairObservations& pair) {
      const auto& p0 = keypoints.at(pair.image_id0);
      const auto& p1 = keypoints.at(pair.image_id1);
      for (const TrackObservation& o : *pair.observations) {
        const Keypoint& k0 = p0[o.keypoint0];
        const Keypoint& k1 = p1[o.keypoint1];
        double x, y;
        Forward(o, k0.x, k0.y, &x, &y);
        next.at(pair.image_id1)[o.keypoint1].Add(o.weight * Robust(x - k1.x, y - k1.y, options.robust_scale), x, y);
        Backward(o, k1.x, k1.y, &x, &y);
        next.at(pair.image_id0)[o.keypoint0].Add(o.weight * Robust(x - k0.x, y - k0.y, options.robust_scale), x, y);
      }
    });
    move_to(next);
  }
  stats.median_disagreement_after_px = disagreement();
  double shift = 0;
  for (const auto& [image_id, points] : keypoints) {
    const auto& sums = prior.at(image_id);
    const auto& from = original.at(image_id);
    for (size_t k = 0; k < points.size(); ++k) {
      if (!(sums[k].w > 0)) continue;
      ++stats.num_keypoints_observed;
      shift += std::hypot(points[k].x - from[k].x, points[k].y - from[k].y);
    }
  }
  if (stats.num_keypoints_observed) stats.mean_shift_px = shift / stats.num_keypoints_observed;
  return stats;
}

}  // namespace cgmatch
