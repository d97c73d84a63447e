// Sub-pixel keypoints for quantized tracks (`--refine_keypoints`): quantization gives every
// image one keypoint per occupied cell so that pairwise matches chain into tracks, but puts it
// on hloc's lattice (or at its best sub-bin's centre), up to max_error / 2 px from where the
// matches it stands for lie. The raw matches behind each written match still say where the
// point is in both images; this moves every keypoint, within its assignment radius, to the
// positions that agree best with all the raw matches of its tracks. Keypoint ids, matches and
// scores stay as the quantization made them: only positions change.
//
// Per written match (k0, k1) of a pair, one TrackObservation: the score-weighted mean of the
// raw matches whose ends were both assigned to k0 and k1 (p0, p1), and the local affine map
// J of the pair's raw matches around p0 (how a shift of the point in image 0 moves it in
// image 1). A point x0 near p0 in image 0 then corresponds to p1 + J (x0 - p0) in image 1;
// where the neighbourhood does not determine J (too few or collinear matches), J = 0 and the
// observation only says where its own ends are. The refinement drives the keypoints towards
// agreement, x1 = p1 + J (x0 - p0) and x0 = p0 + J^-1 (x1 - p1) for every observation, with a
// prior pulling each keypoint to the weighted mean c of its observations' ends with
// prior_weight times their total weight (it fixes where along the matches a track sits), by
// Jacobi iterations: each keypoint becomes the weighted mean of its prior and of the positions
// that its neighbours' current estimates map to, each of those weighted down (Cauchy, scale
// robust_scale) by its distance from the keypoint's current estimate, so that a wrong match
// that survived quantization does not drag its keypoints. With 0 iterations every keypoint is c.
// The defaults were chosen on the temple's triangulation with known poses (docs/quantization.md).
//
// Evidence: wrong or imprecise raw matches that the quantization kept make a keypoint a
// compromise between points. With an EvidenceFilter only the raw matches that agree with
// their pair's two-view geometry build the observations (the matches written stay those of
// every raw match); the plugin supplies COLMAP's fundamental-matrix LO-RANSAC
// (localization/epipolar_evidence.h), db_io estimates no geometry itself.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "db_io/points.h"
#include "db_io/quantizer.h"

namespace cgmatch {

struct TrackObservation {
  uint32_t keypoint0 = 0, keypoint1 = 0;  // Keypoint indices in the pair's image 0 and image 1.
  float x0 = 0, y0 = 0, x1 = 0, y1 = 0;    // Weighted mean raw positions (hloc's convention).
  float j00 = 0, j01 = 0, j10 = 0, j11 = 0;  // d(x1, y1) / d(x0, y0) around (x0, y0); 0: unknown.
  float weight = 0;                        // Sum of the supporting raw matches' scores.
};
static_assert(sizeof(TrackObservation) == 11 * 4, "stored as raw bytes in the database");

// Which raw matches of one pair (in the orientation its observations are made from) are
// evidence: 1 for those, 0 for the rest; the same input must give the same mask.
struct EvidenceFilter {
  std::string description;  // In the job's fingerprint: another filter makes another job.
  std::function<std::vector<uint8_t>(const std::vector<RawMatch>&)> inliers;  // Unset: all.
};

// The raw matches that `filter` keeps, with their assigned ends; all of them when it is unset.
// Returns how many were kept.
size_t KeepEvidence(const EvidenceFilter& filter, std::vector<RawMatch>* raw, std::vector<int64_t>* ids0,
                    std::vector<int64_t>* ids1);

struct KeypointRefinementOptions {
  int iterations = 20;         // Jacobi iterations; 0: each keypoint at its observations' mean.
  double prior_weight = 0.03;  // Weight of the pull to the observations' mean, relative to theirs.
  int local_neighbours = 16;   // The raw matches nearest in image 0 that give the local map J.
  double robust_scale = 2.0;   // Predictions this far (px) from a keypoint count half (Cauchy).
  EvidenceFilter evidence;     // Which raw matches give observations (unset: all).
  void Check() const;
};

// The observations of one pair: `raw` its raw matches, `ids0`/`ids1` the keypoint each end
// was assigned to (-1: none), `matches` the written (one-to-one) matches.
std::vector<TrackObservation> TrackObservationsOf(const std::vector<RawMatch>& raw, const std::vector<int64_t>& ids0,
                                                  const std::vector<int64_t>& ids1,
                                                  const std::vector<FeatureMatch>& matches,
                                                  const KeypointRefinementOptions& options);

// The pair's observations, given to the refinement one pair at a time.
struct PairObservations {
  image_t image_id0 = 0, image_id1 = 0;
  const std::vector<TrackObservation>* observations = nullptr;
};
// Calls `visit` once for every pair that has observations, in the same order on every call.
using ObservationScan = std::function<void(const std::function<void(const PairObservations&)>& visit)>;

struct KeypointRefinementStats {
  size_t num_keypoints = 0;        // Keypoints of the refined images.
  size_t num_keypoints_observed = 0;  // Keypoints with at least one observation (the ones refined).
  double mean_shift_px = 0;        // Mean distance moved, over the observed keypoints.
  // Median over observations of |x1 - p1 - J (x0 - p0)| (0.01 px resolution), before and
  // after: how far the keypoints of a match are from describing the same point.
  double median_disagreement_before_px = 0, median_disagreement_after_px = 0;
};

// `keypoints`: every refined image's keypoints (hloc's convention), updated in place; each
// moves at most `max_shift` px from where it was (the quantizer's assignment radius, which
// every supporting raw end lies within). `scan` is called iterations + 3 times: observations
// stay in the database, and memory holds only the keypoints' positions and sums.
KeypointRefinementStats RefineKeypoints(std::map<image_t, std::vector<Keypoint>>& keypoints,
                                        const ObservationScan& scan, double max_shift,
                                        const KeypointRefinementOptions& options);

}  // namespace cgmatch
