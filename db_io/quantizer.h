// Turning semi-dense matches into repeatable keypoints exactly as hloc's
// `match_dense.match_and_assign` does (docs/method.md §8): one keypoint per
// occupied cell per image, shared by every pair of that image so that matches chain into
// multi-view tracks.
//
// hloc's rule, step by step (`aggregate_matches`, then `assign_matches`):
//  1. Every match end falls into a cell of side ps = max(cell_size, max_error), centred on
//     multiples of ps (in COLMAP pixels: hloc rounds half-to-even, it does not floor), and
//     into a sub-bin of the global lattice of spacing int(max_error), which straddles the
//     cell borders. Cells are numbered in the order they first occur; each bin sums the
//     scores that fall into it (in float64, in hloc's order).
//  2. A cell's keypoint is its best bin's lattice point (the first such bin on ties), its
//     score that bin's sum. With max_keypoints > 0 the keypoints are reordered by
//     descending score (NumPy's argsort, reversed) and cut to max_keypoints.
//  3. Every match end is re-assigned to the nearest keypoint (SciPy's KDTree) within
//     max_error; a match survives if both ends found one and it is the best-scored match
//     of its keypoint on both sides (`get_unique_matches`).
// Everything here works in hloc's pixel convention (first pixel centre at (0, 0)) and in
// float32 where hloc does, so that keypoints, scores and matches are bit-identical.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "db_io/blob.h"
#include "db_io/scipy_kdtree.h"

namespace cgmatch {

// hloc: exactly hloc's match_dense (above). centroid: cgmatch's earlier rule, kept because it
// measures better on reprojection error (docs/quantization.md): the keypoint at the score-weighted mean of
// the best sub-bin of a floor-aligned cell, cells ranked by total score, matches made
// one-to-one greedily by descending score (centroid_quantizer.h).
enum class QuantizationRule { kHloc, kCentroid };
QuantizationRule ParseQuantizationRule(const std::string& name);  // "hloc" or "centroid".

struct QuantizerOptions {
  QuantizationRule rule = QuantizationRule::kHloc;
  double cell_size = 8.0;    // Side of the cells that share one keypoint (px); hloc's cell_size.
  double max_error = 4.0;    // Sub-bin spacing and the re-assignment radius (px); hloc's max_error.
  int max_keypoints = 8192;  // Keypoints kept per image, best first; 0 keeps all (hloc's max_kps).
  void Check() const;
};

// hloc's presets (match_dense.confs) and cgmatch's default, by name. Their preprocessing
// (resize_max 1024) is the matcher's default --resize_max; the network needs no dfactor.
struct QuantizerPreset {
  std::string name;
  double cell_size, max_error;
};
const std::vector<QuantizerPreset>& QuantizerPresets();
const QuantizerPreset& FindQuantizerPreset(const std::string& name);  // Throws invalid_argument.

// hloc's to_cpts for one coordinate: the lattice point of spacing `spacing` that v falls
// to, rounded to two decimals as hloc does; spacing 0 returns v.
float HlocLatticeCoordinate(float v, float spacing);

// A keypoint (hloc convention) with the score hloc writes for it: a float64 sum, because
// NumPy 1.x promotes Counter's `0 + np.float32` to float64.
struct ScoredKeypoint {
  float x = 0, y = 0;
  double score = 0;
};

// Collects one image's match ends and turns them into its keypoints.
class KeypointBinner {
 public:
  virtual ~KeypointBinner() = default;
  virtual void Add(float x, float y, float score) = 0;
  virtual std::vector<ScoredKeypoint> Finalize() const = 0;
};

// The binner of options.rule; exact_positions: every distinct position is its own keypoint
// (localization queries; hloc's max_error = cell_size = 0), whatever the rule.
std::unique_ptr<KeypointBinner> MakeKeypointBinner(const QuantizerOptions& options, bool exact_positions);

// One image's cells and bins. Add the image's match ends pair by pair in hloc's pair order
// and each pair's matches in their order: cell numbers and float64 sums depend on it.
class HlocKeypointBinner : public KeypointBinner {
 public:
  HlocKeypointBinner(const QuantizerOptions& options, bool exact_positions);
  void Add(float x, float y, float score) override;
  std::vector<ScoredKeypoint> Finalize() const override;

 private:
  struct PointKey {
    float x, y;
    bool operator==(const PointKey& o) const { return x == o.x && y == o.y; }
  };
  struct PointHash {
    size_t operator()(const PointKey& k) const;
  };
  struct BinKey {
    uint32_t cell;
    PointKey point;
    bool operator==(const BinKey& o) const { return cell == o.cell && point == o.point; }
  };
  struct BinHash {
    size_t operator()(const BinKey& k) const;
  };
  struct Bin {
    PointKey point;
    double score = 0;
  };
  QuantizerOptions options_;
  bool exact_positions_;
  float cell_spacing_, bin_spacing_;
  std::unordered_map<PointKey, uint32_t, PointHash> cells_;
  std::unordered_map<BinKey, uint32_t, BinHash> bin_index_;
  std::vector<std::vector<Bin>> bins_;  // Per cell, in insertion order.
};

// hloc's assign_keypoints without update: the nearest keypoint within max_error, or -1.
class HlocKeypointAssigner {
 public:
  HlocKeypointAssigner(const std::vector<ScoredKeypoint>& keypoints, double max_error);
  int64_t Assign(float x, float y) const;

 private:
  ScipyKdTree tree_;
  double max_error_;
};

struct AssignedMatches {
  std::vector<FeatureMatch> matches;  // (keypoint in image0, keypoint in image1), by idx1.
  std::vector<float> scores;
};

// hloc's kpids_to_matches0 before the matches0 layout: pairs where both ends have a
// keypoint, then only those that are the best-scored of their keypoint on both sides.
AssignedMatches UniqueMatches(const std::vector<int64_t>& ids0, const std::vector<int64_t>& ids1,
                              const std::vector<float>& scores);

// The keypoint each raw match's ends were assigned to (-1: none), in the raw matches' order.
struct AssignedEnds {
  std::vector<int64_t> ids0, ids1;
};

// Both ends of every match assigned, then made one-to-one by options.rule's rule; `ends`,
// when given, receives the assignment (the keypoint refinement's evidence).
AssignedMatches AssignMatches(const std::vector<RawMatch>& raw, const HlocKeypointAssigner& image0,
                              const HlocKeypointAssigner& image1, QuantizationRule rule = QuantizationRule::kHloc,
                              AssignedEnds* ends = nullptr);

}  // namespace cgmatch
