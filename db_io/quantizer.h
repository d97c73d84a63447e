// Turning semi-dense matches into repeatable keypoints (hloc's match_dense semantics,
// shared/docs/method.md §8): one keypoint per occupied cell per image, shared by every
// pair of that image, so that matches chain into multi-view tracks.
#pragma once

#include <cstdint>
#include <map>
#include <unordered_map>
#include <vector>

#include "db_io/blob.h"

namespace cgmatch {

// One correspondence in COLMAP pixel coordinates (first pixel centre at (0.5, 0.5)).
struct RawMatch {
  float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float score = 1;
};

struct QuantizerOptions {
  double cell_size = 8.0;     // Side of the cells that share one keypoint id (px).
  double max_error = 4.0;     // Sub-bin size and the radius of the final re-assignment (px).
  int max_keypoints = 8192;   // Cells kept per image, best total score first; 0 keeps all.
  void Check() const;
};

// A keypoint together with the total match score of the cell it stands for.
struct ScoredKeypoint {
  Keypoint point;
  float score = 0;
};

// Collects the matches of one image over all its pairs, cell by cell.
class CellAccumulator {
 public:
  explicit CellAccumulator(const QuantizerOptions& options);
  void Add(float x, float y, float score);
  bool empty() const { return cells_.empty(); }
  // One keypoint per kept cell, at the score-weighted mean of the cell's best sub-bin,
  // ordered by cell (row-major), so the result does not depend on the order of Add calls
  // beyond floating-point rounding of the sums.
  std::vector<ScoredKeypoint> Finalize() const;

 private:
  struct Bin {
    double weight = 0, wx = 0, wy = 0, x = 0, y = 0;
    int64_t count = 0;
  };
  struct Cell {
    double score = 0;
    std::map<int64_t, Bin> bins;
  };
  QuantizerOptions options_;
  int sub_bins_per_side_;
  std::map<std::pair<int64_t, int64_t>, Cell> cells_;  // (row, col) -> cell
};

// Keypoints of an image whose coordinates are kept exactly (localization queries): the
// distinct points among its matches, ordered by (y, x).
std::vector<ScoredKeypoint> DistinctPoints(const std::vector<std::pair<Keypoint, float>>& points);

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

struct AssignedMatches {
  std::vector<FeatureMatch> matches;  // Sorted by idx1.
  std::vector<float> scores;
};

// Snaps both ends of every match to the nearest keypoint within max_error, drops those
// that find none, and removes many-to-one matches greedily by descending score (ties by
// keypoint ids) so that no keypoint is matched twice.
AssignedMatches AssignMatches(const std::vector<RawMatch>& raw, const KeypointIndex& index0,
                              const KeypointIndex& index1);

}  // namespace cgmatch
