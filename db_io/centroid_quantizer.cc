#include "db_io/centroid_quantizer.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

namespace cgmatch {

CentroidKeypointBinner::CentroidKeypointBinner(const QuantizerOptions& options)
    : options_(options),
      sub_bins_per_side_(static_cast<int>(std::ceil(options.cell_size / options.max_error - 1e-9))) {
  options_.Check();
}

void CentroidKeypointBinner::Add(float hloc_x, float hloc_y, float score) {
  // COLMAP pixels: cells start at 0.
  const double x = HlocToColmap(static_cast<double>(hloc_x)), y = HlocToColmap(static_cast<double>(hloc_y));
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

std::vector<ScoredKeypoint> CentroidKeypointBinner::Finalize() const {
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
      if (!best || bin.weight > best->weight || (bin.weight == best->weight && bin.count > best->count)) best = &bin;
    }
    const bool weighted = best->weight > 0;
    const double x = weighted ? best->wx / best->weight : best->x / best->count;
    const double y = weighted ? best->wy / best->weight : best->y / best->count;
    keypoints.push_back({static_cast<float>(ColmapToHloc(x)), static_cast<float>(ColmapToHloc(y)), cell.score});
  }
  return keypoints;
}

AssignedMatches GreedyUniqueMatches(const std::vector<int64_t>& ids0, const std::vector<int64_t>& ids1,
                                    const std::vector<float>& scores) {
  struct Candidate {
    uint32_t k0, k1;
    float score;
  };
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < ids0.size(); ++i) {
    if (ids0[i] < 0 || ids1[i] < 0) continue;
    candidates.push_back({static_cast<uint32_t>(ids0[i]), static_cast<uint32_t>(ids1[i]), scores[i]});
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    if (a.k0 != b.k0) return a.k0 < b.k0;
    return a.k1 < b.k1;
  });
  std::unordered_set<uint32_t> used0, used1;
  std::vector<Candidate> kept;
  for (const auto& c : candidates) {
    if (used0.count(c.k0) || used1.count(c.k1)) continue;
    used0.insert(c.k0);
    used1.insert(c.k1);
    kept.push_back(c);
  }
  std::sort(kept.begin(), kept.end(), [](const Candidate& a, const Candidate& b) { return a.k0 < b.k0; });
  AssignedMatches out;
  for (const auto& c : kept) {
    out.matches.push_back({c.k0, c.k1});
    out.scores.push_back(c.score);
  }
  return out;
}

}  // namespace cgmatch
