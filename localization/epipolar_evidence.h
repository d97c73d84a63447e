// The evidence filter of `--refine_keypoints` (db_io/keypoint_refinement.h): a pair's raw
// matches that agree with its epipolar geometry, as COLMAP estimates it (LO-RANSAC with
// 7-point samples and 8-point local optimisation on the raw positions, Sampson distance).
// Semi-dense matchers return wrong matches in regions that do not overlap and imprecise ones
// at depth edges; the quantization keeps them as matches (verification decides later), but
// as evidence for where a keypoint lies they make it a compromise between points.
// Pixels, not normalized coordinates: it needs no intrinsics, and lens distortion that moves
// points by more than max_error_px leaves those matches out of the evidence (they are not
// refined, nothing else changes).
#pragma once

#include <cstdint>
#include <vector>

#include "db_io/keypoint_refinement.h"
#include "db_io/points.h"

namespace cgmatch {

struct EpipolarEvidenceOptions {
  double max_error_px = 1.0;    // Sampson distance of an inlier.
  double confidence = 0.9999;   // RANSAC's stopping confidence.
  // At half inliers, 500 samples include an all-inlier one with 98 % probability; on the
  // temple 500 and 10,000 gave the same reprojection error (0.587 and 0.588 px), and the
  // import took 1.7 s against 6.1 s (docs/quantization.md).
  int max_num_trials = 500;
  int min_num_inliers = 15;     // A pair with fewer gives no evidence (its geometry is a guess).
  void Check() const;           // Throws std::invalid_argument naming the option.
};

// 1 for every raw match within max_error_px of the pair's epipolar geometry, 0 elsewhere (all
// 0 when the geometry cannot be estimated). The same matches always give the same mask: the
// sampler is seeded on every call, not carried from pair to pair (a resumed job must write
// what an uninterrupted one does).
std::vector<uint8_t> EpipolarInliers(const std::vector<RawMatch>& raw, const EpipolarEvidenceOptions& options);

// The filter for KeypointRefinementOptions::evidence, described as "epipolar<max_error_px>px".
EvidenceFilter EpipolarEvidence(const EpipolarEvidenceOptions& options);

}  // namespace cgmatch
