// The classical baseline of every benchmark here: OpenCV SIFT, Lowe's ratio test (0.8) and a
// mutual check. Optionally followed by the same Lucas–Kanade patch refinement the shipped
// network uses (matcher/patch_refinement.h) — a control: it says how much of the network's
// lead over SIFT comes from the refinement rather than from the matches.
#pragma once

#include <string>
#include <vector>

#include "localization/evaluation/homography_evaluation.h"

namespace cgmatch {

struct SiftOptions {
  // Images whose longest side exceeds this are downscaled first (area interpolation, like the
  // network's input) and the matches mapped back to full resolution; 0: no limit.
  int resize_max = 0;
  // Refine each second-image point on the patches of the (downscaled) images with
  // RefineMatchesOnPatches and its default options, exactly as the network's matches are.
  // (The local motion from the two keypoints' scales and orientations instead of the
  // neighbouring matches was tried and did worse: docs/subpixel_refinement.md.)
  bool patch_refinement = false;
};

// Matches of two gray 8-bit image files in COLMAP pixels; throws std::runtime_error
// naming the file that cannot be read.
std::vector<PointMatch> SiftMatches(const std::string& image0, const std::string& image1,
                                    const SiftOptions& options = {});

}  // namespace cgmatch
