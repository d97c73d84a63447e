#include "db_io/quantizer.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace cgmatch {

void QuantizerOptions::Check() const {
  if (!(cell_size >= 1.0)) throw std::invalid_argument("cell_size must be >= 1 px");
  if (!(max_error > 0.0)) throw std::invalid_argument("max_error must be > 0 px");
  if (max_error > cell_size) throw std::invalid_argument("max_error must not exceed cell_size");
  if (max_keypoints < 0) throw std::invalid_argument("max_keypoints must be >= 0 (0: unlimited)");
}

CellAccumulator::CellAccumulator(const QuantizerOptions& options)
    : options_(options),
      sub_bins_per_side_(static_cast<int>(std::ceil(options.cell_size / options.max_error - 1e-9))) {
  options_.Check();
}

void CellAccumulator::Add(float x, float y, float score) {
  const auto col = static_cast<int64_t>(std::floor(x / options_.cell_size));
  const auto row = static_cast<int64_t>(std::floor(y / options_.cell_size));
  auto sub = [&](double v, int64_t cell) {
    const auto s = static_cast<int64_t>(std::floor((v - cell * options_.cell_size) / options_.max_error));
    return std::clamp<int64_t>(s, 0, sub_bins_per_side_ - 1);
  };
  Cell& cell = cells_[{row, col}];
  Bin& bin = cell.bins[sub(y, row) * sub_bins_per_side_ + sub(x, col)];
  const double w = std::max(0.0f, score);
  cell.score += w;
  bin.weight += w;
  bin.wx += w * x;
  bin.wy += w * y;
  bin.x += x;
  bin.y += y;
  ++bin.count;
}

std::vector<ScoredKeypoint> CellAccumulator::Finalize() const {
  std::vector<const std::pair<const std::pair<int64_t, int64_t>, Cell>*> kept;
  kept.reserve(cells_.size());
  for (const auto& entry : cells_) kept.push_back(&entry);
  if (options_.max_keypoints > 0 && kept.size() > static_cast<size_t>(options_.max_keypoints)) {
    // Best total score first; the cell order breaks ties so the choice is deterministic.
    std::stable_sort(kept.begin(), kept.end(),
                     [](const auto* a, const auto* b) { return a->second.score > b->second.score; });
    kept.resize(static_cast<size_t>(options_.max_keypoints));
    std::sort(kept.begin(), kept.end(), [](const auto* a, const auto* b) { return a->first < b->first; });
  }
  std::vector<ScoredKeypoint> keypoints;
  keypoints.reserve(kept.size());
  for (const auto* entry : kept) {
    const Cell& cell = entry->second;
    const Bin* best = nullptr;
    for (const auto& [key, bin] : cell.bins) {
      if (!best || bin.weight > best->weight ||
          (bin.weight == best->weight && bin.count > best->count)) {
        best = &bin;
      }
    }
    ScoredKeypoint kp;
    if (best->weight > 0) {
      kp.point = {static_cast<float>(best->wx / best->weight), static_cast<float>(best->wy / best->weight)};
    } else {
      kp.point = {static_cast<float>(best->x / best->count), static_cast<float>(best->y / best->count)};
    }
    kp.score = static_cast<float>(cell.score);
    keypoints.push_back(kp);
  }
  return keypoints;
}

std::vector<ScoredKeypoint> DistinctPoints(const std::vector<std::pair<Keypoint, float>>& points) {
  std::map<std::pair<float, float>, float> unique;  // (y, x) -> best score
  for (const auto& [p, score] : points) {
    auto [it, inserted] = unique.emplace(std::make_pair(p.y, p.x), score);
    if (!inserted) it->second = std::max(it->second, score);
  }
  std::vector<ScoredKeypoint> keypoints;
  keypoints.reserve(unique.size());
  for (const auto& [yx, score] : unique) keypoints.push_back({{yx.second, yx.first}, score});
  return keypoints;
}

namespace {
int64_t GridKey(int64_t row, int64_t col) {
  return static_cast<int64_t>((static_cast<uint64_t>(row) << 32) ^ static_cast<uint32_t>(col));
}
}  // namespace

KeypointIndex::KeypointIndex(const std::vector<Keypoint>& keypoints, double radius)
    : keypoints_(keypoints), radius_(radius) {
  if (!(radius > 0)) throw std::invalid_argument("KeypointIndex radius must be > 0");
  for (uint32_t i = 0; i < keypoints.size(); ++i) {
    const auto [row, col] = CellOf(keypoints[i].x, keypoints[i].y);
    grid_[GridKey(row, col)].push_back(i);
  }
}

std::pair<int64_t, int64_t> KeypointIndex::CellOf(double x, double y) const {
  return {static_cast<int64_t>(std::floor(y / radius_)), static_cast<int64_t>(std::floor(x / radius_))};
}

int64_t KeypointIndex::Nearest(float x, float y) const {
  const auto [row, col] = CellOf(x, y);
  int64_t best = -1;
  double best_d2 = radius_ * radius_;
  for (int64_t dr = -1; dr <= 1; ++dr) {
    for (int64_t dc = -1; dc <= 1; ++dc) {
      const auto it = grid_.find(GridKey(row + dr, col + dc));
      if (it == grid_.end()) continue;
      for (uint32_t i : it->second) {
        const double dx = keypoints_[i].x - static_cast<double>(x);
        const double dy = keypoints_[i].y - static_cast<double>(y);
        const double d2 = dx * dx + dy * dy;
        if (d2 < best_d2 || (d2 == best_d2 && (best < 0 || i < best))) {
          best_d2 = d2;
          best = i;
        }
      }
    }
  }
  return best;
}

AssignedMatches AssignMatches(const std::vector<RawMatch>& raw, const KeypointIndex& index0,
                              const KeypointIndex& index1) {
  struct Candidate {
    uint32_t k0, k1;
    float score;
  };
  std::vector<Candidate> candidates;
  candidates.reserve(raw.size());
  for (const auto& m : raw) {
    const int64_t k0 = index0.Nearest(m.x0, m.y0);
    if (k0 < 0) continue;
    const int64_t k1 = index1.Nearest(m.x1, m.y1);
    if (k1 < 0) continue;
    candidates.push_back({static_cast<uint32_t>(k0), static_cast<uint32_t>(k1), m.score});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.k0 != b.k0) return a.k0 < b.k0;
    return a.k1 < b.k1;
  });
  std::unordered_map<uint32_t, bool> used0, used1;
  std::vector<Candidate> kept;
  for (const auto& c : candidates) {
    if (used0.count(c.k0) || used1.count(c.k1)) continue;
    used0[c.k0] = used1[c.k1] = true;
    kept.push_back(c);
  }
  std::sort(kept.begin(), kept.end(), [](const Candidate& a, const Candidate& b) { return a.k0 < b.k0; });
  AssignedMatches out;
  out.matches.reserve(kept.size());
  out.scores.reserve(kept.size());
  for (const auto& c : kept) {
    out.matches.push_back({c.k0, c.k1});
    out.scores.push_back(c.score);
  }
  return out;
}

}  // namespace cgmatch
