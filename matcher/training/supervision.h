// Ground truth for the losses of docs/method.md §6 from a known image0 -> image1 mapping (a
// homography here; depth + poses give the same structure): coarse matches P_c^gt with
// the warp-and-check-back consistency ELoFTR uses, and the fine targets of both stages.
#pragma once

#include <torch/torch.h>

#include <functional>

#include "matcher/rendering/homography_pairs.h"

namespace cgmatch {

// Maps [K, 2] points of image0 to image1 (0-based pixel centres), NaN where undefined.
using PointWarp = std::function<torch::Tensor(const torch::Tensor&)>;

torch::Tensor WarpByHomography(const torch::Tensor& points, const std::array<double, 9>& H);

// ELoFTR's ground truth from depth and poses (ReprojectWithDepth: reprojection, then the
// relative depth check against occlusion); `reverse` maps view 1 -> view 0.
torch::Tensor WarpByDepth(const torch::Tensor& points, const DepthGeometry& geometry, bool reverse);

struct CoarseSupervision {
  torch::Tensor i_ids, j_ids;  // [G] GT coarse matches (cells, row-major).
  torch::Tensor matrix;        // [L, S] float 0/1 (P_c^gt).
};

// Coarse point (c, r) sits at image coordinates (8c, 8r), as at inference. A cell of image0
// matches the image1 cell nearest to its warped point when that cell warps back to it.
CoarseSupervision CoarseGroundTruth(const PointWarp& forward, const PointWarp& backward, int64_t h0, int64_t w0,
                                    int64_t h1, int64_t w1);

// Stage-1 targets: for each coarse match, window0 pixel k (coordinate 8c + k - 3.5 per axis)
// warps to image1; target = the inner 8x8 window1 pixel nearest to it. [M, 64] index in
// [0, 64) or -1 where the warped pixel falls outside the window.
torch::Tensor FineStage1Targets(const PointWarp& forward, const torch::Tensor& i_ids, const torch::Tensor& j_ids,
                                int64_t w0, int64_t w1);

}  // namespace cgmatch
