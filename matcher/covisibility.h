// How much of a scene two images share, scored from what the confidence maps W1, W2 are
// computed from alone: the backbone's coarse features and one correlation (docs/method.md
// §2), no transformer and no fine stage, so a pair costs a small part of matching it.
// docs/covisibility.md measures the statistics below against the ground-truth overlap of the
// temple ring and fountain-P11.
#pragma once

#include <cstdint>
#include <vector>

#include "matcher/confidence_map.h"

namespace cgmatch {

struct CovisibilityStats {
  double mean = 0;    // Mean W over the cells of both maps.
  double q90 = 0;     // 90th percentile of W over both maps (nearest rank).
  double spread = 0;  // Standard deviation of W over both maps.
  // The correlation's mutual nearest neighbours, as a share of the smaller map's cells.
  double mutual = 0;
  // The same, each pair (i, j) weighted by W1(i) W2(j): the score (CovisibilityScore).
  double mutual_weighted = 0;
};

// mutual[i]: the cell of w1 that is cell i of w0's mutual nearest neighbour in the
// correlation, or -1 (one entry per cell of w0). Throws std::invalid_argument when a map is
// empty or does not fill its grid, or when `mutual` does not fit the maps.
CovisibilityStats CovisibilityStatsOf(const ConfidenceMap& w0, const ConfidenceMap& w1,
                                      const std::vector<int64_t>& mutual);

// The pair's score in [0, 1], higher for more overlap: the statistic that separated
// overlapping from non-overlapping pairs best (docs/covisibility.md), mutual_weighted.
double CovisibilityScore(const CovisibilityStats& stats);

}  // namespace cgmatch
