#include "matcher/training/losses.h"

namespace cgmatch {

torch::Tensor FocalLoss(const torch::Tensor& probability, const torch::Tensor& labels, double alpha, double gamma) {
  // Dense: each element weighted by 1/count of its class, so that no boolean indexing
  // (a nonzero() and a scatter in the backward pass over the whole L x S matrix) is needed.
  const torch::Tensor p = probability.clamp(1e-6, 1 - 1e-6);
  const torch::Tensor pos = labels > 0.5;
  const int64_t num_pos = pos.sum().item<int64_t>(), num_neg = pos.numel() - num_pos;
  const torch::Tensor per_pos = -alpha * torch::pow(1 - p, gamma) * torch::log(p);
  const torch::Tensor per_neg = -(1 - alpha) * torch::pow(p, gamma) * torch::log(1 - p);
  const torch::Tensor weight = torch::where(pos, torch::full({}, num_pos ? 1.0 / num_pos : 0.0, p.options()),
                                            torch::full({}, num_neg ? 1.0 / num_neg : 0.0, p.options()));
  return (weight * torch::where(pos, per_pos, per_neg)).sum();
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
