// The centroid rule (--quantization centroid): cgmatch's own, kept beside hloc's because
// its keypoints sit at the score-weighted centre of their matches instead of on a lattice,
// which lowers the reprojection error of what COLMAP triangulates from them (docs/quantization.md). Cells are floor-aligned (the cell of COLMAP x is
// floor(x / cell_size)), sub-bins max_error wide inside each cell.
#pragma once

#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "db_io/quantizer.h"

namespace cgmatch {

class CentroidKeypointBinner : public KeypointBinner {
 public:
  explicit CentroidKeypointBinner(const QuantizerOptions& options);
  void Add(float x, float y, float score) override;  // hloc's convention, as RawMatch.
  // One keypoint per kept cell at the score-weighted mean of its best sub-bin, cells
  // ordered row-major; with max_keypoints, the cells of highest total score.
  std::vector<ScoredKeypoint> Finalize() const override;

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

// One-to-one greedily: candidates by descending score (ties by keypoint ids), each kept
// unless one of its keypoints is taken. Rows with an id of -1 are dropped.
AssignedMatches GreedyUniqueMatches(const std::vector<int64_t>& ids0, const std::vector<int64_t>& ids1,
                                    const std::vector<float>& scores);

}  // namespace cgmatch
