#include "matcher/covisibility.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace cgmatch {
namespace {

void CheckFilled(const ConfidenceMap& map) {
  if (map.width <= 0 || map.height <= 0 ||
      map.values.size() != static_cast<size_t>(map.width) * static_cast<size_t>(map.height)) {
    throw std::invalid_argument("confidence map: " + std::to_string(map.values.size()) + " values for a " +
                                std::to_string(map.width) + " x " + std::to_string(map.height) + " grid");
  }
}

// Nearest-rank percentile of sorted values: the smallest value with at least q of them at or below it.
double Percentile(const std::vector<float>& sorted, double q) {
  const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  return sorted[std::clamp<size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

CovisibilityStats CovisibilityStatsOf(const ConfidenceMap& w0, const ConfidenceMap& w1,
                                      const std::vector<int64_t>& mutual) {
  CheckFilled(w0);
  CheckFilled(w1);
  if (mutual.size() != w0.values.size()) {
    throw std::invalid_argument("confidence maps: " + std::to_string(mutual.size()) + " mutual entries for " +
                                std::to_string(w0.values.size()) + " cells");
  }
  CovisibilityStats stats;
  double num_mutual = 0, weighted = 0;
  for (size_t i = 0; i < mutual.size(); ++i) {
    if (mutual[i] < 0) continue;
    if (static_cast<size_t>(mutual[i]) >= w1.values.size()) {
      throw std::invalid_argument("confidence maps: mutual neighbour " + std::to_string(mutual[i]) + " outside the " +
                                  std::to_string(w1.values.size()) + " cells of the second map");
    }
    num_mutual += 1;
    weighted += static_cast<double>(w0.values[i]) * w1.values[static_cast<size_t>(mutual[i])];
  }
  const auto smaller = static_cast<double>(std::min(w0.values.size(), w1.values.size()));
  stats.mutual = num_mutual / smaller;
  stats.mutual_weighted = weighted / smaller;

  std::vector<float> all(w0.values);
  all.insert(all.end(), w1.values.begin(), w1.values.end());
  double sum = 0, sum_sq = 0;
  for (const float v : all) {
    sum += v;
    sum_sq += static_cast<double>(v) * v;
  }
  const auto n = static_cast<double>(all.size());
  stats.mean = sum / n;
  stats.spread = std::sqrt(std::max(0.0, sum_sq / n - stats.mean * stats.mean));
  std::sort(all.begin(), all.end());
  stats.q90 = Percentile(all, 0.90);
  return stats;
}

double CovisibilityScore(const CovisibilityStats& stats) { return stats.mutual_weighted; }

}  // namespace cgmatch
