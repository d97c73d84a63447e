#include "matcher/matcher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <list>
#include <mutex>
#include <optional>

#include "matcher/config_resolution.h"
#include "matcher/image_rotation.h"
#include "matcher/local_scale.h"
#include "matcher/model.h"
#include "matcher/patch_refinement.h"
#include "matcher/process_memory.h"
#include "matcher/weights.h"

namespace cgmatch {
namespace F = torch::nn::functional;

namespace {

std::string FormatFactors(const std::vector<double>& factors) {
  std::string out;
  for (double f : factors) {
    char text[32];
    std::snprintf(text, sizeof(text), "%g", f);
    out += (out.empty() ? "" : ",") + std::string(text);
  }
  return out;
}

int64_t FloorTo32(double v) { return std::max<int64_t>(32, static_cast<int64_t>(std::floor(v / 32.0)) * 32); }

}  // namespace

void SetTorchThreads(int n) {
  if (n < 1) throw std::invalid_argument("the number of torch threads must be >= 1, not " + std::to_string(n));
  torch::set_num_threads(n);
}

int TorchThreads() { return torch::get_num_threads(); }

namespace {

// The backbone features of one orientation of an image.
struct FeatureView {
  BackboneFeatures features;
  int quarter_turns = 0;                  // Clockwise turns applied before the network.
  double downscale = 1;                   // Fed at 1 / this of the usual size (MatcherOptions::scale_search).
  int width = 0, height = 0;              // The turned image.
  int64_t net_width = 0, net_height = 0;  // Network input.
  FloatImage input;                       // The network input's pixels, kept for patch refinement only.
};

class TorchImageFeatures : public ImageFeatures {
 public:
  int width = 0, height = 0;       // Original image.
  std::vector<FeatureView> views;  // views[0]: the image as given; then the other searched turns.
  // With a scale search only: the image, and the downscaled views computed from it the first
  // time a pair of this image is searched (most pairs never are). A list, so that a view
  // handed out stays where it is while another is added; the mutex, because Match may run on
  // several threads at once.
  GrayImage image;
  mutable std::mutex downscaled_mutex;
  mutable std::list<FeatureView> downscaled;

  const FeatureView& View(int quarter_turns) const {
    for (const auto& v : views) {
      if (v.quarter_turns == quarter_turns) return v;
    }
    throw std::logic_error("no features for this rotation");
  }
  size_t NumBytes() const override {
    const auto bytes = [](const FeatureView& v) {
      size_t n = v.input.pixels.size() * sizeof(float);
      for (const auto* t : {&v.features.x1, &v.features.x2, &v.features.coarse}) n += t->numel() * t->element_size();
      return n;
    };
    size_t n = image.pixels.size();
    for (const auto& v : views) n += bytes(v);
    const std::lock_guard<std::mutex> lock(downscaled_mutex);
    for (const auto& v : downscaled) n += bytes(v);
    return n;
  }
};

}  // namespace

std::pair<int64_t, int64_t> NetworkInputSize(int width, int height, int resize_max) {
  const double longest = std::max(width, height);
  const double scale = resize_max > 0 && longest > resize_max ? resize_max / longest : 1.0;
  return {FloorTo32(width * scale), FloorTo32(height * scale)};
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

// Restores torch's default CPU generator when it goes out of scope.
class GeneratorStateGuard {
 public:
  GeneratorStateGuard() : generator_(at::detail::getDefaultCPUGenerator()), state_(generator_.get_state()) {}
  ~GeneratorStateGuard() { generator_.set_state(state_); }
  GeneratorStateGuard(const GeneratorStateGuard&) = delete;
  GeneratorStateGuard& operator=(const GeneratorStateGuard&) = delete;

 private:
  at::Generator generator_;
  at::Tensor state_;
};

// Describe()'s rotations, when several are searched.
std::string RotationsText(const std::vector<int>& quarter_turns, RotationChoice choice) {
  if (quarter_turns.size() < 2) return "";
  std::string text = ", rotations";
  for (size_t i = 0; i < quarter_turns.size(); ++i) text += (i ? "," : " ") + std::to_string(90 * quarter_turns[i]);
  return text + (choice == RotationChoice::kCovisibility ? " (turn by co-visibility)" : "");
}

}  // namespace

struct Matcher::Impl {
  MatcherOptions options;
  MatcherConfig config;
  CgMatchModel model{nullptr};
  std::vector<int> quarter_turns;  // options.rotations, deduplicated, in the given order.
  // options.scale_search, else the weights' metadata, else none; deduplicated, without 1.
  std::vector<double> downscales;
  bool patch_refinement = false;
  // Match() may run on several threads at once: each call times into its own StageTimes and
  // adds them here under the lock.
  std::mutex times_mutex;
  StageTimes times;
  void AddTimes(const StageTimes& call);

  FeatureView ExtractView(const GrayImage& image, double downscale);
  // The view of one turn at one downscale, computed (and kept in the features) on first use.
  const FeatureView& ViewOf(const TorchImageFeatures& features, int quarter_turns, double downscale);
  // The network on two views: the coarse matches, then the fine stage and what follows it
  // (refinement, min_fine_confidence, original pixels). MatchViews is both.
  ModelOutput CoarseOf(const FeatureView& a, const FeatureView& b);
  MatchResult Finish(const FeatureView& a, const FeatureView& b, ModelOutput out);
  MatchResult MatchViews(const FeatureView& a, const FeatureView& b) { return Finish(a, b, CoarseOf(a, b)); }
  // The pair's co-visibility with the second image at one turn, and at its best searched turn.
  CovisibilityResult CovisibilityAt(const TorchImageFeatures& a, const TorchImageFeatures& b, int turns);
  CovisibilityResult BestCovisibility(const TorchImageFeatures& a, const TorchImageFeatures& b);
  bool ChoosesByCovisibility() const {
    return quarter_turns.size() > 1 && options.rotation_choice == RotationChoice::kCovisibility;
  }
  // The turns Match tries: all searched ones, or the best scored one (RotationChoice), which
  // the caller may know already.
  std::vector<int> TurnsToMatch(const TorchImageFeatures& a, const TorchImageFeatures& b,
                                std::optional<int> scored_rotation_deg);
  MatchResult Match(const TorchImageFeatures& a, const TorchImageFeatures& b, std::optional<int> scored_rotation_deg);
};

std::vector<int> Matcher::Impl::TurnsToMatch(const TorchImageFeatures& a, const TorchImageFeatures& b,
                                             std::optional<int> scored_rotation_deg) {
  if (!ChoosesByCovisibility()) return quarter_turns;
  if (!scored_rotation_deg) return {BestCovisibility(a, b).rotation_deg / 90};
  const int turns = QuarterTurnsOf(*scored_rotation_deg);
  if (std::find(quarter_turns.begin(), quarter_turns.end(), turns) == quarter_turns.end()) {
    throw std::invalid_argument("Match: " + std::to_string(*scored_rotation_deg) + " degrees is not a searched rotation");
  }
  return {turns};
}

Matcher::Matcher(const MatcherOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  for (int degrees : options.rotations) {
    const int turns = QuarterTurnsOf(degrees);
    if (std::find(impl_->quarter_turns.begin(), impl_->quarter_turns.end(), turns) == impl_->quarter_turns.end()) {
      impl_->quarter_turns.push_back(turns);
    }
  }
  SafetensorsFile weights;
  if (!options.weights.empty()) weights = ReadSafetensors(options.weights);
  ResolvedMatcherConfig resolved = ResolveMatcherConfig(options, weights.metadata);
  impl_->config = std::move(resolved.config);
  impl_->patch_refinement = resolved.patch_refinement;
  impl_->downscales = std::move(resolved.downscales);
  // Building (and fusing) the modules draws initial values from torch's generator: the
  // process's generator is left as it was. Without weights the model is initialised from
  // seed 0, so that runs (and a resumed run) see the same network.
  // One construction at a time: two guards interleaving would restore each other's seed.
  // (A thread that draws from torch's generator meanwhile still races with this span.)
  static std::mutex construction;
  const std::lock_guard<std::mutex> one_at_a_time(construction);
  const GeneratorStateGuard keep_generator;
  if (options.weights.empty()) {
    auto generator = at::detail::getDefaultCPUGenerator();
    generator.set_current_seed(0);
  }
  impl_->model = CgMatchModel(impl_->config);
  if (!options.weights.empty()) LoadWeights(*impl_->model, weights, options.weights);
  impl_->model->eval();
  impl_->model->Fuse();
}

Matcher::~Matcher() = default;

FeatureView Matcher::Impl::ExtractView(const GrayImage& image, double downscale) {
  FeatureView view;
  view.width = image.width;
  view.height = image.height;
  view.downscale = downscale;
  std::tie(view.net_width, view.net_height) = NetworkInputSize(image.width, image.height, options.resize_max);
  if (downscale != 1) {
    view.net_width = FloorTo32(view.net_width / downscale);
    view.net_height = FloorTo32(view.net_height / downscale);
  }
  torch::Tensor t = torch::from_blob(const_cast<uint8_t*>(image.pixels.data()), {1, 1, image.height, image.width},
                                     torch::kUInt8)
                        .to(torch::kFloat32)
                        .div(255.0);
  if (t.size(2) != view.net_height || t.size(3) != view.net_width) {
    const bool down = view.net_height < t.size(2) || view.net_width < t.size(3);
    t = F::interpolate(t, F::InterpolateFuncOptions()
                              .size(std::vector<int64_t>{view.net_height, view.net_width})
                              .mode(torch::kBilinear)
                              .align_corners(false)
                              .antialias(down));
  }
  if (patch_refinement) {
    const torch::Tensor c = t.contiguous();
    view.input.width = static_cast<int>(view.net_width);
    view.input.height = static_cast<int>(view.net_height);
    view.input.pixels.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  const auto start = std::chrono::steady_clock::now();
  const double peak_before = PeakRssMegabytes();
  view.features = model->ExtractFeatures(t);
  StageTimes call;
  call.ms["backbone"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  call.peak_raise_mb["backbone"] = PeakRssMegabytes() - peak_before;
  AddTimes(call);
  return view;
}

void Matcher::Impl::AddTimes(const StageTimes& call) {
  const std::lock_guard<std::mutex> lock(times_mutex);
  for (const auto& [stage, ms] : call.ms) times.ms[stage] += ms;
  for (const auto& [stage, mb] : call.peak_raise_mb) times.peak_raise_mb[stage] += mb;
}

FeatureMap Matcher::CoarseFeatures(const ImageFeatures& image) const {
  const auto& features = dynamic_cast<const TorchImageFeatures&>(image);
  torch::InferenceMode guard;
  // [1, C, h, w] -> [h, w, C]: one location's channels side by side.
  const torch::Tensor t = features.View(0).features.coarse[0].permute({1, 2, 0}).contiguous().to(torch::kFloat32);
  FeatureMap map;
  map.height = static_cast<int>(t.size(0));
  map.width = static_cast<int>(t.size(1));
  map.channels = static_cast<int>(t.size(2));
  map.values.assign(t.data_ptr<float>(), t.data_ptr<float>() + t.numel());
  return map;
}

std::shared_ptr<const ImageFeatures> Matcher::Extract(const GrayImage& image) const {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != static_cast<size_t>(image.width) * static_cast<size_t>(image.height)) {
    throw std::invalid_argument("GrayImage: pixel buffer does not match its size");
  }
  torch::InferenceMode guard;
  auto out = std::make_shared<TorchImageFeatures>();
  out->width = image.width;
  out->height = image.height;
  // The image as given (every first image of a pair uses it), then each other searched turn.
  // The downscaled views of a scale search wait until a pair of the image is searched.
  out->views.push_back(impl_->ExtractView(image, 1));
  for (int turns : impl_->quarter_turns) {
    if (turns == 0) continue;
    out->views.push_back(impl_->ExtractView(RotateClockwise(image, turns), 1));
    out->views.back().quarter_turns = turns;
  }
  if (!impl_->downscales.empty()) out->image = image;
  return out;
}

const FeatureView& Matcher::Impl::ViewOf(const TorchImageFeatures& features, int quarter_turns, double downscale) {
  if (downscale == 1) return features.View(quarter_turns);
  // One lock per image: a second thread wanting this image's views waits rather than
  // computing the same view again.
  const std::lock_guard<std::mutex> lock(features.downscaled_mutex);
  for (const auto& v : features.downscaled) {
    if (v.quarter_turns == quarter_turns && v.downscale == downscale) return v;
  }
  torch::InferenceMode guard;
  features.downscaled.push_back(
      ExtractView(quarter_turns == 0 ? features.image : RotateClockwise(features.image, quarter_turns), downscale));
  features.downscaled.back().quarter_turns = quarter_turns;
  return features.downscaled.back();
}

ModelOutput Matcher::Impl::CoarseOf(const FeatureView& a, const FeatureView& b) {
  torch::InferenceMode guard;
  ForwardOptions forward;
  forward.confidence_maps = options.confidence_maps;
  StageTimes call;
  forward.times = &call;
  ModelOutput out = model->CoarseStage(a.features, b.features, a.net_height, forward);
  AddTimes(call);
  return out;
}

MatchResult Matcher::Impl::Finish(const FeatureView& a, const FeatureView& b, ModelOutput out) {
  torch::InferenceMode guard;
  ForwardOptions forward;
  StageTimes call;
  forward.times = &call;
  model->FineStage(&out, forward);
  MatchResult result;
  const int64_t m = out.fine.mkpts0_f.size(0);
  // Reference coordinates are 0-based pixel centres of the network input: +0.5 gives
  // COLMAP's convention, then the per-axis scale back to the original image.
  const float sx0 = static_cast<float>(a.width) / a.net_width, sy0 = static_cast<float>(a.height) / a.net_height;
  const float sx1 = static_cast<float>(b.width) / b.net_width, sy1 = static_cast<float>(b.height) / b.net_height;
  const torch::Tensor t0 = out.fine.mkpts0_f.contiguous(), t1 = out.fine.mkpts1_f.contiguous();
  const torch::Tensor tc = out.coarse.mconf.contiguous(), tf = out.fine.fine_confidence.contiguous();
  const auto k0 = t0.accessor<float, 2>(), k1 = t1.accessor<float, 2>();
  const auto conf = tc.accessor<float, 1>(), fine_conf = tf.accessor<float, 1>();
  std::vector<Point2f> net0(m), net1(m);
  for (int64_t i = 0; i < m; ++i) {
    net0[i] = {k0[i][0], k0[i][1]};
    net1[i] = {k1[i][0], k1[i][1]};
  }
  if (patch_refinement) {
    const auto start = std::chrono::steady_clock::now();
    RefineMatchesOnPatches(a.input, b.input, net0, &net1);
    call.ms["refinement"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  AddTimes(call);
  for (int64_t i = 0; i < m; ++i) {
    if (fine_conf[i] < options.min_fine_confidence) continue;
    Point2f p0{(net0[i].x + 0.5f) * sx0, (net0[i].y + 0.5f) * sy0};
    Point2f p1{(net1[i].x + 0.5f) * sx1, (net1[i].y + 0.5f) * sy1};
    // Points of the outermost window pixels can fall half a pixel outside the image; how far
    // the clamp moved any point is reported, so that tests see the points before it.
    const Point2f q0 = p0, q1 = p1;
    p0.x = std::clamp(p0.x, 0.0f, static_cast<float>(a.width));
    p0.y = std::clamp(p0.y, 0.0f, static_cast<float>(a.height));
    p1.x = std::clamp(p1.x, 0.0f, static_cast<float>(b.width));
    p1.y = std::clamp(p1.y, 0.0f, static_cast<float>(b.height));
    for (const float moved : {q0.x - p0.x, q0.y - p0.y, q1.x - p1.x, q1.y - p1.y}) {
      result.max_clamp_px = std::max(result.max_clamp_px, std::abs(moved));
    }
    result.keypoints0.push_back(p0);
    result.keypoints1.push_back(p1);
    result.scores.push_back(conf[i]);
  }
  result.confidence0 = ToMap(out.w0);
  result.confidence1 = ToMap(out.w1);
  return result;
}

MatchResult Matcher::Match(const ImageFeatures& image0, const ImageFeatures& image1) const {
  return impl_->Match(dynamic_cast<const TorchImageFeatures&>(image0), dynamic_cast<const TorchImageFeatures&>(image1),
                      std::nullopt);
}

MatchResult Matcher::Match(const ImageFeatures& image0, const ImageFeatures& image1, int scored_rotation_deg) const {
  return impl_->Match(dynamic_cast<const TorchImageFeatures&>(image0), dynamic_cast<const TorchImageFeatures&>(image1),
                      scored_rotation_deg);
}

bool Matcher::ChoosesRotationByCovisibility() const { return impl_->ChoosesByCovisibility(); }

MatchResult Matcher::Impl::Match(const TorchImageFeatures& a, const TorchImageFeatures& b,
                                 std::optional<int> scored_rotation_deg) {
  // Each searched turn of the second image (or only the best scored one, RotationChoice); the
  // one with the most matches wins (the first listed on a tie), and its keypoints and map are
  // turned back into the original image.
  // Then, with a scale search, when the winner looks off scale: each turn again with the
  // first image downscaled, then the second, by each factor. These candidates are ranked by
  // their coarse matches against the winner's (the same counts unless min_fine_confidence
  // drops some), and only the one that beats it runs the fine stage: most of the search's
  // candidates lose, and the fine stage is about a third of a match.
  // Keypoints come back in original pixels whatever the scale.
  MatchResult best;
  int64_t best_coarse = -1;  // The winner's coarse matches.
  auto keep = [&](MatchResult r, int turns, double downscale0, double downscale1) {
    for (auto& p : r.keypoints1) p = UnrotatePoint(p, turns, b.width, b.height);
    if (!r.confidence1.values.empty()) r.confidence1 = RotateClockwise(r.confidence1, 4 - turns);
    r.rotation_deg = 90 * turns;
    r.relative_scale = downscale0 / downscale1;
    best = std::move(r);
  };
  const std::vector<int> searched = TurnsToMatch(a, b, scored_rotation_deg);
  for (int turns : searched) {
    const FeatureView &v0 = a.View(0), &v1 = b.View(turns);
    ModelOutput coarse = CoarseOf(v0, v1);
    const int64_t num_coarse = coarse.coarse.i_ids.size(0);
    MatchResult r = Finish(v0, v1, std::move(coarse));
    if (best_coarse >= 0 && r.scores.size() <= best.scores.size()) continue;
    best_coarse = num_coarse;
    keep(std::move(r), turns, 1, 1);
  }
  if (downscales.empty()) return best;
  if (!options.scale_search_every_pair && !LooksOffScale(LocalScalesOf(best.keypoints0, best.keypoints1))) {
    return best;
  }
  struct Candidate {
    int turns;
    double downscale0, downscale1;
    const FeatureView *view0, *view1;  // Kept in a and b, which outlive this call.
    ModelOutput coarse;
  };
  std::optional<Candidate> winner;
  for (int turns : searched) {
    for (double f : downscales) {
      for (const auto& [downscale0, downscale1] : {std::pair<double, double>{f, 1}, {1, f}}) {
        const FeatureView &v0 = ViewOf(a, 0, downscale0), &v1 = ViewOf(b, turns, downscale1);
        ModelOutput coarse = CoarseOf(v0, v1);
        if (coarse.coarse.i_ids.size(0) <= best_coarse) continue;
        best_coarse = coarse.coarse.i_ids.size(0);
        winner = Candidate{turns, downscale0, downscale1, &v0, &v1, std::move(coarse)};
      }
    }
  }
  if (winner) {
    keep(Finish(*winner->view0, *winner->view1, std::move(winner->coarse)), winner->turns, winner->downscale0,
         winner->downscale1);
  }
  best.scale_searched = true;
  return best;
}

CovisibilityResult Matcher::Impl::CovisibilityAt(const TorchImageFeatures& a, const TorchImageFeatures& b, int turns) {
  torch::InferenceMode guard;
  const auto start = std::chrono::steady_clock::now();
  const auto maps = model->CovisibilityMaps(a.View(0).features, b.View(turns).features);
  CovisibilityResult r;
  r.confidence0 = ToMap(maps.w0);
  const ConfidenceMap turned = ToMap(maps.w1);  // The grid the mutual neighbours index.
  const torch::Tensor mutual = maps.mutual[0].contiguous();
  r.stats = CovisibilityStatsOf(r.confidence0, turned,
                                std::vector<int64_t>(mutual.data_ptr<int64_t>(), mutual.data_ptr<int64_t>() + mutual.numel()));
  r.confidence1 = RotateClockwise(turned, 4 - turns);
  r.score = CovisibilityScore(r.stats);
  r.rotation_deg = 90 * turns;
  StageTimes call;
  call.ms["covisibility"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  AddTimes(call);
  return r;
}

CovisibilityResult Matcher::Impl::BestCovisibility(const TorchImageFeatures& a, const TorchImageFeatures& b) {
  // Each searched turn of the second image, the best (the first listed on a tie) wins.
  CovisibilityResult best;
  bool have = false;
  for (int turns : quarter_turns) {
    CovisibilityResult r = CovisibilityAt(a, b, turns);
    if (have && r.score <= best.score) continue;
    best = std::move(r);
    have = true;
  }
  return best;
}

CovisibilityResult Matcher::Covisibility(const ImageFeatures& image0, const ImageFeatures& image1) const {
  return impl_->BestCovisibility(dynamic_cast<const TorchImageFeatures&>(image0),
                                 dynamic_cast<const TorchImageFeatures&>(image1));
}

MatchResult Matcher::Match(const GrayImage& image0, const GrayImage& image1) const {
  return Match(*Extract(image0), *Extract(image1));
}

std::map<std::string, double> Matcher::StageMilliseconds() const {
  const std::lock_guard<std::mutex> lock(impl_->times_mutex);
  return impl_->times.ms;
}

std::map<std::string, double> Matcher::StagePeakRaiseMegabytes() const {
  const std::lock_guard<std::mutex> lock(impl_->times_mutex);
  return impl_->times.peak_raise_mb;
}

const MatcherConfig& Matcher::config() const { return impl_->config; }

Refinement Matcher::refinement() const { return impl_->patch_refinement ? Refinement::kPatch : Refinement::kNone; }

std::string Matcher::Describe() const {
  int64_t params = 0;
  for (const auto& p : impl_->model->parameters()) params += p.numel();
  return impl_->config.name + " (" + (impl_->options.weights.empty() ? "random weights, seed 0" : impl_->options.weights) +
         ", " + std::to_string(params) + " parameters in inference form" +
         (impl_->config.fine.centred_subpixel_window ? ", centred sub-pixel window" : "") +
         (impl_->config.fine.quadratic_subpixel ? ", quadratic sub-pixel fit" : "") +
         (impl_->patch_refinement ? ", patch refinement" : "") +
         (impl_->downscales.empty() ? "" : ", scale search " + FormatFactors(impl_->downscales)) + RotationsText(impl_->quarter_turns, impl_->options.rotation_choice) + ")";
}

}  // namespace cgmatch
