#include "matcher/model.h"

#include <chrono>
#include <cmath>

#include "matcher/process_memory.h"

namespace cgmatch {

namespace {

class StageTimer {
 public:
  explicit StageTimer(StageTimes* times)
      : times_(times), last_(std::chrono::steady_clock::now()), last_peak_(times ? PeakRssMegabytes() : 0) {}
  void Lap(const std::string& stage) {
    if (!times_) return;
    const auto now = std::chrono::steady_clock::now();
    const double peak = PeakRssMegabytes();
    times_->ms[stage] += std::chrono::duration<double, std::milli>(now - last_).count();
    times_->peak_raise_mb[stage] += peak - last_peak_;
    last_ = now;
    last_peak_ = peak;
  }

 private:
  StageTimes* times_;
  std::chrono::steady_clock::time_point last_;
  double last_peak_;
};

torch::Tensor CellCoordinates(const torch::Tensor& cells, int64_t w, double scale) {
  return torch::stack({cells.remainder(w), cells.div(w, "floor")}, 1).to(torch::kFloat32) * scale;
}

}  // namespace

CgMatchModelImpl::CgMatchModelImpl(const MatcherConfig& config) : config_(config) {
  config_.Check();
  backbone = register_module("backbone", RepVGGBackbone(config_.backbone));
  confidence = register_module("confidence", ConfidenceEstimator(config_.d_model(), config_.confidence));
  loftr_coarse = register_module("loftr_coarse", CoarseTransformer(config_.d_model(), config_.coarse, config_.confidence));
  fine_preprocess = register_module("fine_preprocess", FinePreprocess(config_));
}

void CgMatchModelImpl::Fuse() {
  backbone->Fuse();
  fine_preprocess->Fuse();
}

ModelOutput CgMatchModelImpl::forward(const torch::Tensor& image0, const torch::Tensor& image1,
                                      const ForwardOptions& options) {
  for (const auto* image : {&image0, &image1}) {
    if (image->dim() != 4 || image->size(1) != 1 || image->size(2) % 32 != 0 || image->size(3) % 32 != 0) {
      throw std::invalid_argument("matcher input must be [N, 1, H, W] with H and W multiples of 32");
    }
  }
  StageTimer timer(options.times);
  BackboneFeatures f0, f1;
  if (image0.sizes() == image1.sizes()) {
    // One batched backbone pass for same-size pairs, as the reference.
    const BackboneFeatures both = backbone->forward(torch::cat({image0, image1}, 0));
    const int64_t n = image0.size(0);
    f0 = {both.x1.slice(0, 0, n), both.x2.slice(0, 0, n), both.coarse.slice(0, 0, n)};
    f1 = {both.x1.slice(0, n), both.x2.slice(0, n), both.coarse.slice(0, n)};
  } else {
    f0 = backbone->forward(image0);
    f1 = backbone->forward(image1);
  }
  timer.Lap("backbone");
  ModelOutput out = MatchFeatures(f0, f1, image0.size(2), options);
  return out;
}

BackboneFeatures CgMatchModelImpl::ExtractFeatures(const torch::Tensor& image) {
  if (image.dim() != 4 || image.size(1) != 1 || image.size(2) % 32 != 0 || image.size(3) % 32 != 0) {
    throw std::invalid_argument("matcher input must be [N, 1, H, W] with H and W multiples of 32");
  }
  return backbone->forward(image);
}

ConfidenceEstimatorImpl::MapsAndMutual CgMatchModelImpl::CovisibilityMaps(const BackboneFeatures& f0,
                                                                          const BackboneFeatures& f1) {
  return confidence->ForwardWithMutual(f0.coarse, f1.coarse);
}

ModelOutput CgMatchModelImpl::MatchFeatures(const BackboneFeatures& f0, const BackboneFeatures& f1,
                                            int64_t image0_height, const ForwardOptions& options) {
  ModelOutput out = CoarseStage(f0, f1, image0_height, options);
  FineStage(&out, options);
  return out;
}

ModelOutput CgMatchModelImpl::CoarseStage(const BackboneFeatures& f0, const BackboneFeatures& f1,
                                          int64_t image0_height, const ForwardOptions& options) {
  StageTimer timer(options.times);
  ModelOutput out;
  out.features0 = f0;
  out.features1 = f1;
  const torch::Tensor& c0 = out.features0.coarse;
  const torch::Tensor& c1 = out.features1.coarse;
  if (config_.confidence.mode != AttentionMode::kEloftr || options.confidence_maps) {
    std::tie(out.w0, out.w1) = confidence->forward(c0, c1);
  }
  timer.Lap("confidence");
  const bool guided = config_.confidence.mode != AttentionMode::kEloftr;
  auto [t0, t1] = loftr_coarse->forward(c0, c1, guided ? out.w0 : torch::Tensor(), guided ? out.w1 : torch::Tensor());
  const int64_t h0 = c0.size(2), w0 = c0.size(3), h1 = c1.size(2), w1 = c1.size(3);
  out.feat_c0 = t0.flatten(2).transpose(1, 2);
  out.feat_c1 = t1.flatten(2).transpose(1, 2);
  timer.Lap("transformer");

  if (options.keep_conf_matrix) {
    out.conf_matrix = ConfidenceMatrix(out.feat_c0, out.feat_c1, config_.coarse_matching);
    if (options.forced_matches) {
      out.coarse = *options.forced_matches;
      out.coarse.mconf = out.conf_matrix.index({out.coarse.b_ids, out.coarse.i_ids, out.coarse.j_ids});
    } else {
      out.coarse = MutualNearestMatches(out.conf_matrix, h0, w0, h1, w1, config_.coarse_matching);
    }
  } else {
    out.coarse = MutualNearestFromFeatures(out.feat_c0, out.feat_c1, h0, w0, h1, w1, config_.coarse_matching);
  }
  const double scale = static_cast<double>(image0_height) / static_cast<double>(h0);
  out.mkpts0_c = CellCoordinates(out.coarse.i_ids, w0, scale);
  out.mkpts1_c = CellCoordinates(out.coarse.j_ids, w1, scale);
  timer.Lap("coarse_matching");
  return out;
}

void CgMatchModelImpl::FineStage(ModelOutput* result, const ForwardOptions& options) {
  StageTimer timer(options.times);
  ModelOutput& out = *result;
  // The transformer outputs as [N, C, h, w] again: feat_c is their flattened, transposed view.
  const int64_t C = out.features0.coarse.size(1), w0 = out.features0.coarse.size(3), w1 = out.features1.coarse.size(3);
  const torch::Tensor t0 = out.feat_c0.transpose(1, 2).reshape(out.features0.coarse.sizes());
  const torch::Tensor t1 = out.feat_c1.transpose(1, 2).reshape(out.features1.coarse.sizes());
  const int64_t m = out.coarse.i_ids.size(0);
  torch::Tensor feat_f0, feat_f1;
  if (m > 0) {
    const double inv = 1.0 / std::sqrt(static_cast<double>(C));
    const torch::Tensor fine0 = fine_preprocess->forward(t0 * inv, out.features0.x2, out.features0.x1);
    const torch::Tensor fine1 = fine_preprocess->forward(t1 * inv, out.features1.x2, out.features1.x1);
    const int64_t w = config_.fine.window;
    feat_f0 = CropUpsampledWindows(fine0, out.coarse.b_ids, out.coarse.i_ids, w0, w, 0);
    feat_f1 = CropUpsampledWindows(fine1, out.coarse.b_ids, out.coarse.j_ids, w1, w + 2, 1);
  } else {
    feat_f0 = torch::zeros({0, 64, config_.fine_dim()}, t0.options());
    feat_f1 = torch::zeros({0, 100, config_.fine_dim()}, t0.options());
  }
  timer.Lap("fpn");
  // Supervision (training, and validation in eval mode) needs the stage-1 matrix conf_f,
  // which the chunked inference path does not keep.
  const bool supervised = is_training() || options.keep_conf_matrix;
  out.fine = supervised ? MatchFine(feat_f0, feat_f1, out.mkpts0_c, out.mkpts1_c, config_.fine)
                        : MatchFineInChunks(feat_f0, feat_f1, out.mkpts0_c, out.mkpts1_c, config_.fine);
  timer.Lap("fine");
}

}  // namespace cgmatch
