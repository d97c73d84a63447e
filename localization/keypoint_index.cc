#include "localization/keypoint_index.h"

#include <cmath>
#include <stdexcept>

namespace cgmatch {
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

}  // namespace cgmatch
