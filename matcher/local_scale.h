// How a pair's matches scale the image locally, to tell whether the pair as given was matched
// at the right scale (MatcherOptions::scale_search runs only when it looks not).
#pragma once

#include <vector>

#include "matcher/image_types.h"

namespace cgmatch {

// For each match, the median over its nearest neighbours in the first image of
// |second-image offset| / |first-image offset|. Matches at the right scale give ratios that
// agree near 1 (a plane, or a 3-D scene seen from similar distances); a zoom gives ratios
// that agree away from 1; failed matches give ratios that disagree or lie far above 1
// (random second points are far apart where their first points are neighbours).
struct LocalScaleStats {
  int num_matches = 0;
  double median_log2_ratio = 0;  // log2 of the median local ratio (second image / first).
  double agreement = 0;          // Fraction of matches whose ratio is within 1.25x of the median.
};

// At most 1024 matches (evenly spaced in the given order) are used, so the cost is bounded.
LocalScaleStats LocalScalesOf(const std::vector<Point2f>& keypoints0, const std::vector<Point2f>& keypoints1,
                              int neighbours = 6);

// Whether a pair's matches look off scale: fewer than 16, agreement below 0.5, or a median
// ratio past 1.25x either way.
bool LooksOffScale(const LocalScaleStats& stats);

}  // namespace cgmatch
