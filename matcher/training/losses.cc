#include "matcher/training/losses.h"

namespace cgmatch {

torch::Tensor FocalLoss(const torch::Tensor& probability, const torch::Tensor& labels, double alpha, double gamma) {
  const torch::Tensor p = probability.clamp(1e-6, 1 - 1e-6);
  const torch::Tensor pos = labels > 0.5, neg = ~pos;
  torch::Tensor loss = torch::zeros({}, p.options());
  if (pos.any().item<bool>()) {
    const torch::Tensor pp = p.index({pos});
    loss = loss + (-alpha * torch::pow(1 - pp, gamma) * torch::log(pp)).mean();
  }
  if (neg.any().item<bool>()) {
    const torch::Tensor pn = p.index({neg});
    loss = loss + (-(1 - alpha) * torch::pow(pn, gamma) * torch::log(1 - pn)).mean();
  }
  return loss;
}

LossTerms ComputeLosses(const ModelOutput& out, const CoarseSupervision& gt, const torch::Tensor& stage1_targets,
                        const PointWarp& forward, const LossWeights& weights) {
  LossTerms t;
  const auto opts = out.conf_matrix.options();
  t.coarse = FocalLoss(out.conf_matrix[0], gt.matrix, weights.focal_alpha, weights.focal_gamma);

  // L_f on the inner 8x8 x 8x8 stage-1 matrix, positives only (the targets).
  const int64_t m = out.fine.conf_f.size(0);
  t.fine = torch::zeros({}, opts);
  t.subpixel = torch::zeros({}, opts);
  if (m > 0) {
    const torch::Tensor inner = out.fine.conf_f.view({m, 64, 10, 10}).slice(2, 1, 9).slice(3, 1, 9).reshape({m, 64, 64});
    const torch::Tensor valid = stage1_targets >= 0;
    if (valid.any().item<bool>()) {
      const torch::Tensor rows = torch::arange(m, torch::kLong).view({m, 1}).expand({m, 64}).index({valid});
      const torch::Tensor cols = torch::arange(64, torch::kLong).view({1, 64}).expand({m, 64}).index({valid});
      const torch::Tensor p = inner.index({rows, cols, stage1_targets.index({valid})}).clamp(1e-6, 1 - 1e-6);
      t.fine = (-weights.focal_alpha * torch::pow(1 - p, weights.focal_gamma) * torch::log(p)).mean();
    }
    // L_s: the stage-2 offset against where mkpts0_f truly lands, for offsets the 3x3
    // window can express (|offset| < 1 per axis).
    torch::Tensor target;
    {
      torch::NoGradGuard no_grad;
      target = forward(out.fine.mkpts0_f.detach()) - out.fine.mkpts1_stage1.detach();
    }
    const torch::Tensor ok = torch::isfinite(target).all(1) & (target.abs() < 1).all(1);
    if (ok.any().item<bool>()) {
      t.subpixel = (out.fine.expectation.index({ok}) - target.index({ok})).pow(2).sum(1).mean();
    }
  }

  // L_m: co-visibility labels are the row/column sums of P_c^gt.
  t.confidence = torch::zeros({}, opts);
  if (weights.confidence > 0 && out.w0.defined()) {
    const torch::Tensor label0 = gt.matrix.sum(1).clamp_max(1), label1 = gt.matrix.sum(0).clamp_max(1);
    t.confidence = 0.5 * (torch::binary_cross_entropy(out.w0.reshape(-1).clamp(1e-6, 1 - 1e-6), label0) +
                          torch::binary_cross_entropy(out.w1.reshape(-1).clamp(1e-6, 1 - 1e-6), label1));
  }
  t.total = weights.coarse * t.coarse + weights.fine * t.fine + weights.subpixel * t.subpixel +
            weights.confidence * t.confidence;
  return t;
}

}  // namespace cgmatch
