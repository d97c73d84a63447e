#include "matcher/fine_matching.h"

#include <cmath>

namespace cgmatch {

namespace {

// Per axis, the vertex of the parabola through the stage-1 similarity (the logits of its
// softmax over window1) at the stage-1 pixel and its two neighbours: (l - r) / (2 (l - 2c + r)),
// within half a pixel; 0 where the three values are not a peak. Inner pixels 0..7 are padded
// 1..8, so the neighbours always exist.
torch::Tensor QuadraticPeakOffset(const torch::Tensor& sim, const torch::Tensor& idx_l, const torch::Tensor& idx_r,
                                  int64_t w) {
  const int64_t m = sim.size(0), wp = w + 2;
  const torch::Tensor rows = torch::arange(m, idx_l.options());
  const torch::Tensor s = sim.index({rows, idx_l}).view({m, wp, wp});
  const torch::Tensor cy = idx_r.div(w, "floor") + 1, cx = idx_r.remainder(w) + 1;
  auto at = [&](const torch::Tensor& y, const torch::Tensor& x) { return s.index({rows, y, x}); };
  const torch::Tensor centre = at(cy, cx);
  auto vertex = [&](const torch::Tensor& l, const torch::Tensor& r) {
    const torch::Tensor curvature = l - 2 * centre + r;
    return torch::where(curvature < 0, (l - r) / (2 * curvature), torch::zeros_like(curvature)).clamp(-0.5, 0.5);
  };
  return torch::stack({vertex(at(cy, cx - 1), at(cy, cx + 1)), vertex(at(cy - 1, cx), at(cy + 1, cx))}, 1);
}

}  // namespace

FineMatches MatchFine(const torch::Tensor& feat_f0, const torch::Tensor& feat_f1, const torch::Tensor& mkpts0_c,
                      const torch::Tensor& mkpts1_c, const FineConfig& config) {
  const int64_t m = feat_f0.size(0), c = feat_f0.size(2), w = config.window, slice = config.local_regress_slicedim;
  const int64_t wp = w + 2;  // Padded window of image1.
  FineMatches out;
  const auto opts = mkpts0_c.options();
  if (m == 0) {
    out.mkpts0_f = mkpts0_c;
    out.mkpts1_stage1 = out.mkpts1_f = mkpts1_c;
    out.conf_f = torch::zeros({0, w * w, wp * wp}, opts);
    out.expectation = torch::zeros({0, 2}, opts);
    out.idx_l = out.idx_r = torch::zeros({0}, opts.dtype(torch::kLong));
    out.fine_confidence = torch::zeros({0}, opts);
    return out;
  }
  // The divisor is sqrt(C) over the first C - slice channels (not sqrt(C - slice)), as the reference.
  const double inv = 1.0 / std::sqrt(static_cast<double>(c));
  const torch::Tensor a0 = feat_f0.slice(2, 0, c - slice) * inv, a1 = feat_f1.slice(2, 0, c - slice) * inv;
  const torch::Tensor sim = torch::bmm(a0, a1.transpose(1, 2));  // [M, 64, 100]
  out.conf_f = torch::softmax(sim, 1) * torch::softmax(sim, 2);
  const torch::Tensor inner = out.conf_f.view({m, w * w, wp, wp}).slice(2, 1, wp - 1).slice(3, 1, wp - 1).reshape({m, -1});
  const torch::Tensor idx = inner.argmax(1);  // First maximum over 64 x 64.
  out.fine_confidence = inner.gather(1, idx.unsqueeze(1)).squeeze(1);
  out.idx_l = idx.div(w * w, "floor");
  out.idx_r = idx.remainder(w * w);
  const double half = (w - 1) / 2.0;
  auto offset = [&](const torch::Tensor& k) {
    return torch::stack({k.remainder(w), k.div(w, "floor")}, 1).to(opts.dtype()) - half;
  };
  out.mkpts0_f = mkpts0_c + offset(out.idx_l);
  out.mkpts1_stage1 = mkpts1_c + offset(out.idx_r);

  // Stage 2: 3x3 patch of the stage-2 similarity. ELoFTR builds its padded indices from the
  // inner index without the +1 shift (-1 wraps to the far border, as the reference's
  // indexing); centred adds it, so the patch is the stage-1 pixel and its 8 neighbours.
  const torch::Tensor b0 = feat_f0.slice(2, c - slice, c);
  const torch::Tensor b1 = feat_f1.slice(2, c - slice, c) / std::sqrt(static_cast<double>(slice));
  const torch::Tensor rows = torch::arange(m, opts.dtype(torch::kLong));
  const torch::Tensor q = b0.index({rows, out.idx_l});                            // [M, slice]
  const torch::Tensor sim2 = torch::bmm(b1, q.unsqueeze(2)).squeeze(2).view({m, wp, wp});  // [M, 10, 10]
  const int64_t shift = config.centred_subpixel_window ? 1 : 0;
  const torch::Tensor xr = out.idx_r.remainder(w) + shift, yr = out.idx_r.div(w, "floor") + shift;
  const torch::Tensor d = torch::arange(-1, 2, opts.dtype(torch::kLong));
  const torch::Tensor py = (yr.view({-1, 1, 1}) + d.view({1, 3, 1})).add(wp).remainder(wp);
  const torch::Tensor px = (xr.view({-1, 1, 1}) + d.view({1, 1, 3})).add(wp).remainder(wp);
  const torch::Tensor patch = sim2.index({rows.view({-1, 1, 1}), py.expand({m, 3, 3}), px.expand({m, 3, 3})});
  const torch::Tensor p = torch::softmax(patch.reshape({m, 9}) / config.local_regress_temperature, 1).view({m, 3, 3});
  const torch::Tensor grid = d.to(opts.dtype());
  const torch::Tensor ex = (p.sum(1) * grid.view({1, 3})).sum(1);
  const torch::Tensor ey = (p.sum(2) * grid.view({1, 3})).sum(1);
  out.expectation = torch::stack({ex, ey}, 1);
  out.mkpts1_f = out.mkpts1_stage1 + (config.quadratic_subpixel ? QuadraticPeakOffset(sim, out.idx_l, out.idx_r, w)
                                                                 : out.expectation);
  return out;
}

FineMatches MatchFineInChunks(const torch::Tensor& feat_f0, const torch::Tensor& feat_f1, const torch::Tensor& mkpts0_c,
                              const torch::Tensor& mkpts1_c, const FineConfig& config, int64_t chunk) {
  const int64_t m = feat_f0.size(0);
  if (m <= chunk) {
    FineMatches out = MatchFine(feat_f0, feat_f1, mkpts0_c, mkpts1_c, config);
    out.conf_f = torch::Tensor();
    return out;
  }
  std::vector<torch::Tensor> p0, p1s, p1, ex, il, ir, fc;
  for (int64_t i = 0; i < m; i += chunk) {
    const int64_t end = std::min(m, i + chunk);
    const FineMatches part = MatchFine(feat_f0.slice(0, i, end), feat_f1.slice(0, i, end), mkpts0_c.slice(0, i, end),
                                       mkpts1_c.slice(0, i, end), config);
    p0.push_back(part.mkpts0_f);
    p1s.push_back(part.mkpts1_stage1);
    p1.push_back(part.mkpts1_f);
    ex.push_back(part.expectation);
    il.push_back(part.idx_l);
    ir.push_back(part.idx_r);
    fc.push_back(part.fine_confidence);
  }
  FineMatches out;
  out.mkpts0_f = torch::cat(p0);
  out.mkpts1_stage1 = torch::cat(p1s);
  out.mkpts1_f = torch::cat(p1);
  out.expectation = torch::cat(ex);
  out.idx_l = torch::cat(il);
  out.idx_r = torch::cat(ir);
  out.fine_confidence = torch::cat(fc);
  return out;
}

}  // namespace cgmatch
