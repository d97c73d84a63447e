#include "db_io/quantizer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "db_io/centroid_quantizer.h"
#include "db_io/numpy_argsort.h"

namespace cgmatch {

QuantizationRule ParseQuantizationRule(const std::string& name) {
  if (name == "hloc") return QuantizationRule::kHloc;
  if (name == "centroid") return QuantizationRule::kCentroid;
  throw std::invalid_argument("unknown quantization rule '" + name + "' (known: hloc, centroid)");
}

void QuantizerOptions::Check() const {
  if (!(cell_size > 0) || !std::isfinite(cell_size)) throw std::invalid_argument("cell_size must be > 0 px");
  if (!(max_error > 0) || !std::isfinite(max_error)) throw std::invalid_argument("max_error must be > 0 px");
  if (max_keypoints < 0) throw std::invalid_argument("max_keypoints must be >= 0 (0: unlimited)");
  if (rule == QuantizationRule::kCentroid && max_error > cell_size) {
    throw std::invalid_argument("the centroid rule needs max_error <= cell_size");
  }
}

std::unique_ptr<KeypointBinner> MakeKeypointBinner(const QuantizerOptions& options, bool exact_positions) {
  if (options.rule == QuantizationRule::kCentroid && !exact_positions) {
    return std::make_unique<CentroidKeypointBinner>(options);
  }
  return std::make_unique<HlocKeypointBinner>(options, exact_positions);
}

const std::vector<QuantizerPreset>& QuantizerPresets() {
  static const std::vector<QuantizerPreset> presets = {
      {"cgmatch", 8, 4},
      {"loftr", 1, 1},
      {"loftr_aachen", 8, 2},
      {"loftr_superpoint", 4, 4},
  };
  return presets;
}

const QuantizerPreset& FindQuantizerPreset(const std::string& name) {
  std::string known;
  for (const auto& preset : QuantizerPresets()) {
    if (preset.name == name) return preset;
    known += (known.empty() ? "" : ", ") + preset.name;
  }
  throw std::invalid_argument("unknown preset '" + name + "' (known: " + known + ")");
}

// np.round(np.round((v + 0.5) / ps) * ps - 0.5, 2) on float32: every step rounds to
// float32 (NumPy does not widen an array by a Python scalar), np.round is half-to-even,
// and rounding to 2 decimals is multiply, rint, divide, all in float32. The file is
// compiled without FMA contraction so that no step is fused.
float HlocLatticeCoordinate(float v, float spacing) {
  if (!(spacing > 0.0f)) return v;
  // The lattice starts at COLMAP's pixel corner 0: hloc's (v + 0.5) and (... - 0.5).
  const float cell = std::nearbyint(HlocToColmap(v) / spacing);
  const float point = ColmapToHloc(cell * spacing);
  return std::nearbyint(point * 100.0f) / 100.0f + 0.0f;  // + 0: -0 and 0 are one key, as in Python.
}

size_t HlocKeypointBinner::PointHash::operator()(const PointKey& k) const {
  uint32_t x, y;
  std::memcpy(&x, &k.x, 4);
  std::memcpy(&y, &k.y, 4);
  return std::hash<uint64_t>()((static_cast<uint64_t>(x) << 32) | y);
}

size_t HlocKeypointBinner::BinHash::operator()(const BinKey& k) const {
  return PointHash()(k.point) * 1000003u ^ k.cell;
}

HlocKeypointBinner::HlocKeypointBinner(const QuantizerOptions& options, bool exact_positions)
    : options_(options), exact_positions_(exact_positions) {
  options_.Check();
  // hloc: ps = max(cell_size, max_error) for cells, int(max_error) for bins.
  cell_spacing_ = exact_positions ? 0.0f : static_cast<float>(std::max(options.cell_size, options.max_error));
  bin_spacing_ = exact_positions ? 0.0f : static_cast<float>(std::trunc(options.max_error));
}

void HlocKeypointBinner::Add(float x, float y, float score) {
  const PointKey cell{HlocLatticeCoordinate(x, cell_spacing_) + 0.0f, HlocLatticeCoordinate(y, cell_spacing_) + 0.0f};
  const auto [it, new_cell] = cells_.emplace(cell, static_cast<uint32_t>(bins_.size()));
  if (new_cell) bins_.emplace_back();
  const uint32_t cell_id = it->second;
  const PointKey bin{HlocLatticeCoordinate(x, bin_spacing_) + 0.0f, HlocLatticeCoordinate(y, bin_spacing_) + 0.0f};
  auto& cell_bins = bins_[cell_id];
  const auto [bit, new_bin] = bin_index_.emplace(BinKey{cell_id, bin}, static_cast<uint32_t>(cell_bins.size()));
  if (new_bin) cell_bins.push_back({bin, 0.0});
  cell_bins[bit->second].score += static_cast<double>(score);
}

std::vector<ScoredKeypoint> HlocKeypointBinner::Finalize() const {
  std::vector<ScoredKeypoint> keypoints;
  keypoints.reserve(bins_.size());
  std::vector<double> scores;
  scores.reserve(bins_.size());
  for (const auto& cell_bins : bins_) {
    // Counter.most_common(1): the first bin with the highest sum.
    const Bin* best = &cell_bins[0];
    for (const Bin& bin : cell_bins) {
      if (bin.score > best->score) best = &bin;
    }
    keypoints.push_back({best->point.x, best->point.y, best->score});
    scores.push_back(best->score);
  }
  // hloc ranks only when max_kps is set, and its localization queries never have it.
  if (options_.max_keypoints == 0 || exact_positions_) return keypoints;
  const std::vector<int64_t> ascending = NumpyArgsort(scores);
  const size_t keep = std::min(ascending.size(), static_cast<size_t>(options_.max_keypoints));
  std::vector<ScoredKeypoint> ranked;
  ranked.reserve(keep);
  for (size_t i = 0; i < keep; ++i) ranked.push_back(keypoints[ascending[ascending.size() - 1 - i]]);
  return ranked;
}

namespace {
std::vector<std::array<double, 2>> TreePoints(const std::vector<ScoredKeypoint>& keypoints) {
  std::vector<std::array<double, 2>> points;
  points.reserve(keypoints.size());
  for (const auto& k : keypoints) points.push_back({k.x, k.y});
  return points;
}
}  // namespace

HlocKeypointAssigner::HlocKeypointAssigner(const std::vector<ScoredKeypoint>& keypoints, double max_error)
    : tree_(TreePoints(keypoints)), max_error_(max_error) {}

int64_t HlocKeypointAssigner::Assign(float x, float y) const {
  if (tree_.size() == 0) return -1;
  const ScipyKdTree::Neighbor nearest = tree_.Nearest({x, y});
  return nearest.distance <= max_error_ ? nearest.index : -1;
}

namespace {

// get_unique_matches' uid sets: for every keypoint id, the row with the highest score,
// taking the first such row in the order np.argsort leaves the rows of one id.
std::vector<int64_t> BestRowPerId(const std::vector<int64_t>& ids, const std::vector<float>& scores) {
  const std::vector<int64_t> order = NumpyArgsort(ids);
  std::vector<int64_t> best;
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    int64_t winner = order[i];
    for (; j < order.size() && ids[order[j]] == ids[order[i]]; ++j) {
      if (scores[order[j]] > scores[winner]) winner = order[j];
    }
    best.push_back(winner);
    i = j;
  }
  std::sort(best.begin(), best.end());
  return best;
}

}  // namespace

AssignedMatches UniqueMatches(const std::vector<int64_t>& ids0, const std::vector<int64_t>& ids1,
                              const std::vector<float>& scores) {
  std::vector<int64_t> valid0, valid1;
  std::vector<float> valid_scores;
  for (size_t i = 0; i < ids0.size(); ++i) {
    if (ids0[i] < 0 || ids1[i] < 0) continue;
    valid0.push_back(ids0[i]);
    valid1.push_back(ids1[i]);
    valid_scores.push_back(scores[i]);
  }
  const std::vector<int64_t> best0 = BestRowPerId(valid0, valid_scores);
  const std::vector<int64_t> best1 = BestRowPerId(valid1, valid_scores);
  std::vector<int64_t> rows;
  std::set_intersection(best0.begin(), best0.end(), best1.begin(), best1.end(), std::back_inserter(rows));
  std::sort(rows.begin(), rows.end(), [&](int64_t a, int64_t b) { return valid0[a] < valid0[b]; });
  AssignedMatches out;
  out.matches.reserve(rows.size());
  out.scores.reserve(rows.size());
  for (int64_t r : rows) {
    out.matches.push_back({static_cast<uint32_t>(valid0[r]), static_cast<uint32_t>(valid1[r])});
    out.scores.push_back(valid_scores[r]);
  }
  return out;
}

AssignedMatches AssignMatches(const std::vector<RawMatch>& raw, const HlocKeypointAssigner& image0,
                              const HlocKeypointAssigner& image1, QuantizationRule rule, AssignedEnds* ends) {
  AssignedEnds local;
  AssignedEnds& assigned = ends ? *ends : local;
  std::vector<int64_t>& ids0 = assigned.ids0;
  std::vector<int64_t>& ids1 = assigned.ids1;
  ids0.resize(raw.size());
  ids1.resize(raw.size());
  std::vector<float> scores(raw.size());
  for (size_t i = 0; i < raw.size(); ++i) {
    ids0[i] = image0.Assign(raw[i].x0, raw[i].y0);
    ids1[i] = image1.Assign(raw[i].x1, raw[i].y1);
    scores[i] = raw[i].score;
  }
  return rule == QuantizationRule::kHloc ? UniqueMatches(ids0, ids1, scores) : GreedyUniqueMatches(ids0, ids1, scores);
}

}  // namespace cgmatch
