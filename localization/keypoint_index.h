// Snapping a query's match ends to a reference image's keypoints (COLMAP pixels) when
// localizing against a model: the nearest keypoint within a radius.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "db_io/blob.h"

namespace cgmatch {

// Nearest keypoint within a radius, by a uniform grid of that radius.
class KeypointIndex {
 public:
  KeypointIndex(const std::vector<Keypoint>& keypoints, double radius);
  // Index of the nearest keypoint within the radius (ties: lower index), or -1.
  int64_t Nearest(float x, float y) const;

 private:
  std::pair<int64_t, int64_t> CellOf(double x, double y) const;
  std::vector<Keypoint> keypoints_;
  double radius_;
  std::unordered_map<int64_t, std::vector<uint32_t>> grid_;
};

}  // namespace cgmatch
