#include "matcher/training/losses.h"

namespace cgmatch {

namespace {

// The focal loss with its gradient computed in the forward pass. Written with autograd, the
// ~10 element-wise operations over the whole L x S matrix each keep a buffer for their own
// backward; here only the gradient is kept (60-80 MB less per tiny-model pair, step time
// unchanged within noise: docs/speed.md) and the backward is one multiplication. Every element is first treated as a negative; the
// few positives are then overwritten by index.
class FocalLossFunction : public torch::autograd::Function<FocalLossFunction> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& probability,
                               const torch::Tensor& labels, double alpha, double gamma) {
    constexpr double kEps = 1e-6;
    const torch::Tensor flat = probability.reshape(-1);
    const torch::Tensor positives = (labels.reshape(-1) > 0.5).nonzero().reshape(-1);
    const int64_t num_pos = positives.size(0), num_neg = flat.numel() - num_pos;
    const double w_pos = num_pos ? 1.0 / num_pos : 0.0, w_neg = num_neg ? 1.0 / num_neg : 0.0;
    // Negatives: l = -(1-a) p^g log(1-p), dl/dp = -(1-a) (g p^(g-1) log(1-p) - p^g / (1-p)).
    const torch::Tensor p = flat.clamp(kEps, 1 - kEps);
    const torch::Tensor log_q = torch::log1p(-p), p_g1 = torch::pow(p, gamma - 1), p_g = p_g1 * p;
    const torch::Tensor neg_loss = p_g * log_q;
    torch::Tensor grad = (gamma * p_g1 * log_q - p_g / (1 - p)).mul_(-(1 - alpha) * w_neg);
    // Positives: l = -a (1-p)^g log p, dl/dp = -a (-g (1-p)^(g-1) log p + (1-p)^g / p).
    const torch::Tensor pp = p.index({positives}), q = 1 - pp, log_p = torch::log(pp), q_g1 = torch::pow(q, gamma - 1);
    const torch::Tensor pos_loss = q_g1 * q * log_p;
    grad.index_put_({positives}, (-gamma * q_g1 * log_p + q_g1 * q / pp) * (-alpha * w_pos));
    // clamp passes no gradient outside its range.
    grad.mul_(((flat >= kEps) & (flat <= 1 - kEps)).to(grad.scalar_type()));
    ctx->save_for_backward({grad.view(probability.sizes())});
    const torch::Tensor neg_sum = neg_loss.sum() - neg_loss.index({positives}).sum();
    return -(1 - alpha) * w_neg * neg_sum - alpha * w_pos * pos_loss.sum();
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_output) {
    const torch::Tensor grad = ctx->get_saved_variables()[0];
    return {grad * grad_output[0], torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor FocalLoss(const torch::Tensor& probability, const torch::Tensor& labels, double alpha, double gamma) {
  return FocalLossFunction::apply(probability, labels.detach(), alpha, gamma);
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
      const auto index_options = stage1_targets.options().dtype(torch::kLong);
      const torch::Tensor rows = torch::arange(m, index_options).view({m, 1}).expand({m, 64}).index({valid});
      const torch::Tensor cols = torch::arange(64, index_options).view({1, 64}).expand({m, 64}).index({valid});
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
