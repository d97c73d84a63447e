// Training part of a model (train config `train_only`), with every BatchNorm's running
// statistics and every other parameter as loaded:
// - "fine": the fine FPN (`fine_preprocess.`) alone, so the coarse matches are exactly those of
//   the init weights and only stage 1 and stage 2 of the fine matching can change;
// - "subpixel": the stage-2 features alone, the last `local_regress_slicedim` output channels of
//   the fine FPN's last convolution, so the stage-1 pixels stay too and only the sub-pixel
//   offsets can change.
// Both revive a stage 2 that collapsed under ELoFTR's up-left window
// (docs/subpixel_refinement.md) without the drift in real-image accuracy that every full
// fine-tune on generated data has shown.
#pragma once

#include <string>

#include "matcher/model.h"

namespace cgmatch {

// The weight whose last `slice` output rows make the stage-2 features (training form; the
// convolution has no bias, as the reference's).
inline const std::string kSubpixelWeight = "fine_preprocess.layer1_outconv2.3.weight";

// requires_grad only on the parameters whose names start with `prefix` (kSubpixelWeight: that
// tensor alone); throws if none does (e.g. a fused model).
void RestrictGradientsToPrefix(CgMatchModel& model, const std::string& prefix);

// Puts every BatchNorm in eval mode (running statistics used and left alone); call after train().
void FreezeBatchNormStatistics(torch::nn::Module& model);

// Zeroes the gradient of the rows of kSubpixelWeight that stage 1 reads
// (all but the last `slice`). With weight decay 0 AdamW then leaves those rows exactly as they
// were (zero first and second moments give a zero update).
void MaskStage1RowsOfTheGradient(CgMatchModel& model, int64_t slice);

// The last `slice` rows of kSubpixelWeight (a copy), and writing them back: `subpixel_init:
// random` keeps a fresh model's rows across loading the init weights.
torch::Tensor SubpixelRows(CgMatchModel& model, int64_t slice);
void SetSubpixelRows(CgMatchModel& model, const torch::Tensor& rows, int64_t slice);

// `subpixel_init: stage1`: the stage-2 rows become copies of the first `slice` stage-1 rows.
// Trained stage-1 features already correlate most at the true match, so the stage-2 softmax
// starts peaked and informative; a fresh init starts small and flat, where the gradient of a
// product of two small features is small too, and learns no faster than the collapsed rows.
void CopyStage1RowsIntoSubpixel(CgMatchModel& model, int64_t slice);

}  // namespace cgmatch
