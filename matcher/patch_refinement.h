// Sub-pixel refinement of matches on the image intensities (Lucas–Kanade with a local affine
// motion). Stage 1 of the fine matching puts a match on a whole pixel of the network input and
// the quadratic fit recovers only part of the remaining offset (docs/subpixel_refinement.md), while the intensities around the match still hold it: each second-image point moves
// to where the patch around it, mapped by the affine motion of the neighbouring matches, best
// fits the patch around the first-image point up to gain and bias. Classical, not learned —
// what KLT trackers do, and pixel-perfect SfM does with features instead of intensities.
// Plain C++ (no torch), so the sanitizer job covers it.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "matcher/image_types.h"

namespace cgmatch {

struct FloatImage {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;  // Row-major, width * height.
};

// Defaults chosen on measurements (docs/subpixel_refinement.md): 13×13 patches and a 24 px
// neighbourhood beat 9×9 / 16 px on the fountain pairs, the temple pairs and the synthetic warps
// alike; larger patches or neighbourhoods, a second pass, or dropping the points left unmoved
// did not help pose accuracy.
struct PatchRefinementOptions {
  int patch_radius = 6;          // Patches of (2r + 1)² pixels.
  double neighbourhood = 24;     // Matches whose first point lies this close (L∞, px) give the local affine motion.
  int min_neighbours = 6;        // Fewer (the match itself included): the point is not moved.
  int max_iterations = 10;       // Gauss–Newton steps.
  double max_shift = 1.0;        // A larger move is not trusted: the point stays where it was.
  double min_correlation = 0.9;  // Normalised cross-correlation of the fitted patches below this: not moved.
  void Check() const;
};

struct PatchRefinementStats {
  size_t refined = 0;  // Points moved.
  size_t kept = 0;     // Points left where they were (see the options for why).
};

// Refines points1 in place; points0 stay. Coordinates are 0-based pixel centres (the centre of
// pixel (c, r) is (c, r)), as inside the network. Throws std::invalid_argument on mismatched
// sizes or bad options.
PatchRefinementStats RefineMatchesOnPatches(const FloatImage& image0, const FloatImage& image1,
                                            const std::vector<Point2f>& points0, std::vector<Point2f>* points1,
                                            const PatchRefinementOptions& options = {});

}  // namespace cgmatch
