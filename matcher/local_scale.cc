#include "matcher/local_scale.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace cgmatch {
namespace {

constexpr int kMaxMatches = 1024;
constexpr int kMinMatches = 16;
constexpr double kTolerance = 1.25;      // A ratio within this factor of 1 (or of the median) agrees.
constexpr double kMinOffsetPx = 2;       // Nearer neighbours are the same place, their ratio noise.

double Median(std::vector<double> v) {
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

}  // namespace

LocalScaleStats LocalScalesOf(const std::vector<Point2f>& keypoints0, const std::vector<Point2f>& keypoints1,
                              int neighbours) {
  if (keypoints0.size() != keypoints1.size()) throw std::invalid_argument("LocalScalesOf: keypoint counts differ");
  if (neighbours < 1) throw std::invalid_argument("LocalScalesOf: neighbours must be >= 1");
  LocalScaleStats stats;
  stats.num_matches = static_cast<int>(keypoints0.size());
  const size_t n = keypoints0.size();
  const size_t used = std::min<size_t>(n, kMaxMatches);
  std::vector<size_t> index(used);
  for (size_t i = 0; i < used; ++i) index[i] = i * n / used;
  std::vector<double> log_ratios;
  std::vector<std::pair<double, size_t>> nearest;
  for (size_t i : index) {
    nearest.clear();
    for (size_t j : index) {
      const double d = std::hypot(keypoints0[j].x - keypoints0[i].x, keypoints0[j].y - keypoints0[i].y);
      if (d >= kMinOffsetPx) nearest.emplace_back(d, j);
    }
    if (nearest.empty()) continue;
    const size_t k = std::min<size_t>(neighbours, nearest.size());
    std::partial_sort(nearest.begin(), nearest.begin() + k, nearest.end());
    std::vector<double> own;
    for (size_t m = 0; m < k; ++m) {
      const size_t j = nearest[m].second;
      const double d1 = std::hypot(keypoints1[j].x - keypoints1[i].x, keypoints1[j].y - keypoints1[i].y);
      own.push_back(std::log2(std::max(d1, 1e-6) / nearest[m].first));
    }
    log_ratios.push_back(Median(own));
  }
  if (log_ratios.empty()) return stats;
  stats.median_log2_ratio = Median(log_ratios);
  const double tolerance = std::log2(kTolerance);
  const auto agree = std::count_if(log_ratios.begin(), log_ratios.end(),
                                   [&](double r) { return std::abs(r - stats.median_log2_ratio) <= tolerance; });
  stats.agreement = static_cast<double>(agree) / log_ratios.size();
  return stats;
}

bool LooksOffScale(const LocalScaleStats& stats) {
  return stats.num_matches < kMinMatches || stats.agreement < 0.5 ||
         std::abs(stats.median_log2_ratio) > std::log2(kTolerance);
}

}  // namespace cgmatch
