#include "matcher/training/partial_training.h"

#include <stdexcept>

namespace cgmatch {

namespace {

torch::Tensor Parameter(CgMatchModel& model, const std::string& name) {
  const auto params = model->named_parameters();
  const torch::Tensor* p = params.find(name);
  if (p == nullptr) throw std::invalid_argument("train_only: the model has no parameter " + name);
  return *p;
}

}  // namespace

void RestrictGradientsToPrefix(CgMatchModel& model, const std::string& prefix) {
  bool any = false;
  for (auto& item : model->named_parameters()) {
    const bool train = item.key().rfind(prefix, 0) == 0;
    item.value().set_requires_grad(train);
    any = any || train;
  }
  if (!any) throw std::invalid_argument("train_only: the model has no parameter under " + prefix);
}

void FreezeBatchNormStatistics(torch::nn::Module& model) {
  for (const auto& m : model.modules()) {
    if (m->as<torch::nn::BatchNorm2dImpl>() != nullptr) m->eval();
  }
}

void MaskStage1RowsOfTheGradient(CgMatchModel& model, int64_t slice) {
  torch::NoGradGuard no_grad;
  torch::Tensor p = Parameter(model, kSubpixelWeight);
  if (p.grad().defined()) p.mutable_grad().slice(0, 0, p.size(0) - slice).zero_();
}

torch::Tensor SubpixelRows(CgMatchModel& model, int64_t slice) {
  const torch::Tensor p = Parameter(model, kSubpixelWeight);
  return p.slice(0, p.size(0) - slice, p.size(0)).detach().clone();
}

void SetSubpixelRows(CgMatchModel& model, const torch::Tensor& rows, int64_t slice) {
  torch::NoGradGuard no_grad;
  torch::Tensor p = Parameter(model, kSubpixelWeight);
  p.slice(0, p.size(0) - slice, p.size(0)).copy_(rows);
}

void CopyStage1RowsIntoSubpixel(CgMatchModel& model, int64_t slice) {
  torch::Tensor p = Parameter(model, kSubpixelWeight);
  if (p.size(0) < 2 * slice) throw std::invalid_argument("subpixel_init stage1: fewer stage-1 rows than stage-2 rows");
  SetSubpixelRows(model, p.slice(0, 0, slice).detach().clone(), slice);
}

}  // namespace cgmatch
