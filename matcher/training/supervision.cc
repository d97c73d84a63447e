#include "matcher/training/supervision.h"

namespace cgmatch {

torch::Tensor WarpByHomography(const torch::Tensor& points, const std::array<double, 9>& H) {
  const torch::Tensor h = torch::tensor(std::vector<double>(H.begin(), H.end()), torch::kFloat64).view({3, 3});
  const torch::Tensor p = torch::cat({points.to(torch::kFloat64), torch::ones({points.size(0), 1}, torch::kFloat64)}, 1);
  const torch::Tensor q = torch::matmul(p, h.t());
  const torch::Tensor z = q.select(1, 2).unsqueeze(1);
  torch::Tensor out = q.slice(1, 0, 2) / z;
  out.masked_fill_((z <= 0).expand({-1, 2}), std::numeric_limits<double>::quiet_NaN());  // Behind the plane.
  return out.to(torch::kFloat32);
}

torch::Tensor WarpByDepth(const torch::Tensor& points, const DepthGeometry& g, bool reverse) {
  constexpr double kMaxRelativeDepth = 0.2;  // ELoFTR's depth-consistency threshold.
  const torch::Tensor p = points.to(torch::kFloat64).contiguous();
  const auto a = p.accessor<double, 2>();
  torch::Tensor out = torch::full({p.size(0), 2}, std::numeric_limits<double>::quiet_NaN(), torch::kFloat64);
  auto o = out.accessor<double, 2>();
  for (int64_t k = 0; k < p.size(0); ++k) {
    if (!std::isfinite(a[k][0]) || !std::isfinite(a[k][1])) continue;
    Eigen::Vector2d q;
    const bool ok = reverse ? ReprojectWithDepth({a[k][0], a[k][1]}, g.depth1, g.camera1, g.pose1, g.depth0, g.camera0,
                                                 g.pose0, kMaxRelativeDepth, &q)
                            : ReprojectWithDepth({a[k][0], a[k][1]}, g.depth0, g.camera0, g.pose0, g.depth1, g.camera1,
                                                 g.pose1, kMaxRelativeDepth, &q);
    if (ok) o[k][0] = q.x(), o[k][1] = q.y();
  }
  return out.to(torch::kFloat32);
}

namespace {

torch::Tensor GridPoints(int64_t h, int64_t w) {
  const torch::Tensor ys = torch::arange(h, torch::kFloat32).view({h, 1}).expand({h, w});
  const torch::Tensor xs = torch::arange(w, torch::kFloat32).view({1, w}).expand({h, w});
  return torch::stack({xs.reshape(-1), ys.reshape(-1)}, 1) * 8;  // [h*w, 2]
}

// Nearest cell index of points in image coordinates, -1 outside the grid.
torch::Tensor NearestCell(const torch::Tensor& points, int64_t h, int64_t w) {
  const torch::Tensor c = torch::round(points / 8);
  const torch::Tensor x = c.select(1, 0), y = c.select(1, 1);
  const torch::Tensor inside = (x >= 0) & (x < w) & (y >= 0) & (y < h) & torch::isfinite(x) & torch::isfinite(y);
  torch::Tensor index = (y * w + x).nan_to_num(-1).to(torch::kLong);
  return torch::where(inside, index, torch::full_like(index, -1));
}

}  // namespace

CoarseSupervision CoarseGroundTruth(const PointWarp& forward, const PointWarp& backward, int64_t h0, int64_t w0,
                                    int64_t h1, int64_t w1) {
  const torch::Tensor to1 = NearestCell(forward(GridPoints(h0, w0)), h1, w1);   // [L]
  const torch::Tensor to0 = NearestCell(backward(GridPoints(h1, w1)), h0, w0);  // [S]
  const torch::Tensor rows = torch::arange(h0 * w0, torch::kLong);
  const torch::Tensor valid = to1 >= 0;
  const torch::Tensor back = torch::where(valid, to0.index({to1.clamp_min(0)}), torch::full_like(to1, -1));
  const torch::Tensor consistent = valid & (back == rows);
  CoarseSupervision gt;
  gt.i_ids = rows.index({consistent});
  gt.j_ids = to1.index({consistent});
  gt.matrix = torch::zeros({h0 * w0, h1 * w1});
  gt.matrix.index_put_({gt.i_ids, gt.j_ids}, torch::ones({gt.i_ids.size(0)}));
  return gt;
}

torch::Tensor FineStage1Targets(const PointWarp& forward, const torch::Tensor& i_ids, const torch::Tensor& j_ids,
                                int64_t w0, int64_t w1) {
  const int64_t m = i_ids.size(0);
  const torch::Tensor k = torch::arange(8, torch::kFloat32) - 3.5f;
  const torch::Tensor ky = k.view({8, 1}).expand({8, 8}).reshape(-1), kx = k.view({1, 8}).expand({8, 8}).reshape(-1);
  const torch::Tensor c0 = torch::stack({i_ids.remainder(w0), i_ids.div(w0, "floor")}, 1).to(torch::kFloat32) * 8;
  const torch::Tensor c1 = torch::stack({j_ids.remainder(w1), j_ids.div(w1, "floor")}, 1).to(torch::kFloat32) * 8;
  const torch::Tensor pixels = (c0.unsqueeze(1) + torch::stack({kx, ky}, 1).unsqueeze(0)).reshape({-1, 2});  // [M*64, 2]
  const torch::Tensor warped = forward(pixels).view({m, 64, 2});
  // Window1 inner pixel q sits at 8 * cell + q - 3.5.
  const torch::Tensor q = torch::round(warped - c1.unsqueeze(1) + 3.5f);
  const torch::Tensor qx = q.select(2, 0), qy = q.select(2, 1);
  const torch::Tensor inside = (qx >= 0) & (qx < 8) & (qy >= 0) & (qy < 8) & torch::isfinite(qx) & torch::isfinite(qy);
  const torch::Tensor index = (qy * 8 + qx).nan_to_num(-1).to(torch::kLong);
  return torch::where(inside, index, torch::full_like(index, -1));
}

}  // namespace cgmatch
