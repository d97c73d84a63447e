#include "matcher/matcher.h"

#include <chrono>
#include <cmath>

#include "matcher/model.h"
#include "matcher/weights.h"

namespace cgmatch {
namespace F = torch::nn::functional;

void MatcherOptions::Check() const {
  MatcherConfigByName(config);
  if (resize_max < 0 || (resize_max > 0 && resize_max < 32)) throw std::invalid_argument("resize_max must be 0 or >= 32");
  if (num_threads < 0) throw std::invalid_argument("num_threads must be >= 0");
}

namespace {

class TorchImageFeatures : public ImageFeatures {
 public:
  BackboneFeatures features;
  int width = 0, height = 0;              // Original image.
  int64_t net_width = 0, net_height = 0;  // Network input.
  size_t NumBytes() const override {
    size_t n = 0;
    for (const auto* t : {&features.x1, &features.x2, &features.coarse}) n += t->numel() * t->element_size();
    return n;
  }
};

}  // namespace

std::pair<int64_t, int64_t> NetworkInputSize(int width, int height, int resize_max) {
  const double longest = std::max(width, height);
  const double scale = resize_max > 0 && longest > resize_max ? resize_max / longest : 1.0;
  auto round32 = [](double v) { return std::max<int64_t>(32, static_cast<int64_t>(std::floor(v / 32.0)) * 32); };
  return {round32(width * scale), round32(height * scale)};
}

namespace {

ConfidenceMap ToMap(const torch::Tensor& w) {
  ConfidenceMap map;
  if (!w.defined()) return map;
  const torch::Tensor t = w[0][0].contiguous();
  map.height = static_cast<int>(t.size(0));
  map.width = static_cast<int>(t.size(1));
  map.values.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  return map;
}

}  // namespace

struct Matcher::Impl {
  MatcherOptions options;
  MatcherConfig config;
  CgMatchModel model{nullptr};
  StageTimes times;
};

Matcher::Matcher(const MatcherOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  if (options.num_threads > 0) torch::set_num_threads(options.num_threads);
  impl_->config = MatcherConfigByName(options.config);
  if (options.threshold >= 0) impl_->config.coarse_matching.threshold = options.threshold;
  if (options.max_matches >= 0) impl_->config.coarse_matching.max_matches = options.max_matches;
  // Without weights the model is randomly initialised from a fixed seed, so that runs
  // (and a resumed run) see the same network.
  SafetensorsFile weights;
  if (!options.weights.empty()) {
    weights = ReadSafetensors(options.weights);
    // Weights trained with another attention mode (the ablations) say so in their metadata.
    const auto it = weights.metadata.find("attention");
    if (it != weights.metadata.end()) impl_->config.confidence.mode = AttentionModeFromString(it->second);
  } else {
    torch::manual_seed(0);
  }
  impl_->model = CgMatchModel(impl_->config);
  if (!options.weights.empty()) LoadWeights(*impl_->model, weights, options.weights);
  impl_->model->eval();
  impl_->model->Fuse();
}

Matcher::~Matcher() = default;

std::shared_ptr<const ImageFeatures> Matcher::Extract(const GrayImage& image) const {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<size_t>(image.width) * static_cast<size_t>(image.height)) {
    throw std::invalid_argument("GrayImage: pixel buffer does not match its size");
  }
  torch::InferenceMode guard;
  auto out = std::make_shared<TorchImageFeatures>();
  out->width = image.width;
  out->height = image.height;
  std::tie(out->net_width, out->net_height) = NetworkInputSize(image.width, image.height, impl_->options.resize_max);
  torch::Tensor t = torch::from_blob(const_cast<uint8_t*>(image.pixels.data()), {1, 1, image.height, image.width},
                                     torch::kUInt8)
                        .to(torch::kFloat32)
                        .div(255.0);
  if (t.size(2) != out->net_height || t.size(3) != out->net_width) {
    const bool down = out->net_height < t.size(2) || out->net_width < t.size(3);
    t = F::interpolate(t, F::InterpolateFuncOptions()
                              .size(std::vector<int64_t>{out->net_height, out->net_width})
                              .mode(torch::kBilinear)
                              .align_corners(false)
                              .antialias(down));
  }
  const auto start = std::chrono::steady_clock::now();
  out->features = impl_->model->ExtractFeatures(t);
  impl_->times.ms["backbone"] += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

MatchResult Matcher::Match(const ImageFeatures& image0, const ImageFeatures& image1) const {
  const auto& a = dynamic_cast<const TorchImageFeatures&>(image0);
  const auto& b = dynamic_cast<const TorchImageFeatures&>(image1);
  torch::InferenceMode guard;
  ForwardOptions options;
  options.confidence_maps = impl_->options.confidence_maps;
  options.times = &impl_->times;
  const ModelOutput out = impl_->model->MatchFeatures(a.features, b.features, a.net_height, options);
  MatchResult result;
  const int64_t m = out.fine.mkpts0_f.size(0);
  // Reference coordinates are 0-based pixel centres of the network input: +0.5 gives
  // COLMAP's convention, then the per-axis scale back to the original image.
  const float sx0 = static_cast<float>(a.width) / a.net_width, sy0 = static_cast<float>(a.height) / a.net_height;
  const float sx1 = static_cast<float>(b.width) / b.net_width, sy1 = static_cast<float>(b.height) / b.net_height;
  const torch::Tensor t0 = out.fine.mkpts0_f.contiguous(), t1 = out.fine.mkpts1_f.contiguous();
  const torch::Tensor tc = out.coarse.mconf.contiguous();
  const auto k0 = t0.accessor<float, 2>(), k1 = t1.accessor<float, 2>();
  const auto conf = tc.accessor<float, 1>();
  for (int64_t i = 0; i < m; ++i) {
    Point2f p0{(k0[i][0] + 0.5f) * sx0, (k0[i][1] + 0.5f) * sy0};
    Point2f p1{(k1[i][0] + 0.5f) * sx1, (k1[i][1] + 0.5f) * sy1};
    // Points of the outermost window pixels can fall half a pixel outside the image.
    p0.x = std::clamp(p0.x, 0.0f, static_cast<float>(a.width));
    p0.y = std::clamp(p0.y, 0.0f, static_cast<float>(a.height));
    p1.x = std::clamp(p1.x, 0.0f, static_cast<float>(b.width));
    p1.y = std::clamp(p1.y, 0.0f, static_cast<float>(b.height));
    result.keypoints0.push_back(p0);
    result.keypoints1.push_back(p1);
    result.scores.push_back(conf[i]);
  }
  result.confidence0 = ToMap(out.w0);
  result.confidence1 = ToMap(out.w1);
  return result;
}

MatchResult Matcher::Match(const GrayImage& image0, const GrayImage& image1) const {
  return Match(*Extract(image0), *Extract(image1));
}

std::map<std::string, double> Matcher::StageMilliseconds() const { return impl_->times.ms; }

std::string Matcher::Describe() const {
  int64_t params = 0;
  for (const auto& p : impl_->model->parameters()) params += p.numel();
  return impl_->config.name + " (" + (impl_->options.weights.empty() ? "random weights, seed 0" : impl_->options.weights) +
         ", " + std::to_string(params) + " parameters in inference form)";
}

}  // namespace cgmatch
