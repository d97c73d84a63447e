// The losses of docs/method.md §6: focal L_c on the dual-softmax matrix, focal L_f on the
// stage-1 fine matrix, masked L2 L_s on the stage-2 positions, and the BCE co-visibility
// loss L_m on the confidence maps (weight β).
#pragma once

#include <torch/torch.h>

#include "matcher/model.h"
#include "matcher/training/supervision.h"
#include "matcher/training/train_config.h"

namespace cgmatch {

struct LossTerms {
  torch::Tensor total, coarse, fine, subpixel, confidence;
};

// Focal loss of a probability matrix against 0/1 labels: positives and negatives averaged
// separately, as LoFTR.
torch::Tensor FocalLoss(const torch::Tensor& probability, const torch::Tensor& labels, double alpha, double gamma);

// `out` must come from a forward pass with keep_conf_matrix and the ground-truth matches
// forced; `stage1_targets` from FineStage1Targets for those matches.
LossTerms ComputeLosses(const ModelOutput& out, const CoarseSupervision& gt, const torch::Tensor& stage1_targets,
                        const PointWarp& forward, const LossWeights& weights);

}  // namespace cgmatch
