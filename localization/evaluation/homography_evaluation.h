// Homography benchmark metrics (graf): mean matching accuracy (the fraction of matches whose
// ground-truth reprojection error is below a threshold) and the AUC of the corner error of
// the homography estimated from the matches (the OpenCV SIFT baseline: sift_baseline.h).
// Matches are PointMatch (COLMAP convention); the Oxford homographies map 0-based pixel centres
// (hloc's convention), so the matches are converted before H is applied.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "db_io/points.h"

namespace cgmatch {

struct HomographyEvalOptions {
  std::vector<double> mma_thresholds{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  std::vector<double> auc_thresholds{3, 5, 10};
  double ransac_threshold = 3.0;  // OpenCV findHomography RANSAC reprojection threshold (px).
};

struct HomographyPairResult {
  size_t num_matches = 0;
  std::vector<double> mma;         // Per mma_threshold.
  double corner_error = 1e9;       // Mean corner distance of the estimate (1e9: no estimate).
};

using Matrix3 = std::array<double, 9>;  // Row-major.

Matrix3 ReadOxfordHomography(const std::string& path);

// H applied to the point (x, y), dehomogenised.
std::array<double, 2> ApplyHomography(const Matrix3& H, double x, double y);

HomographyPairResult EvaluateHomographyPair(const std::vector<PointMatch>& matches, const Matrix3& H, int width,
                                            int height, const HomographyEvalOptions& options);

// Area under the recall-vs-error curve up to each threshold, normalised to [0, 1] (the
// pose/homography AUC of SuperGlue and LoFTR).
std::vector<double> ErrorAuc(std::vector<double> errors, const std::vector<double>& thresholds);

}  // namespace cgmatch
