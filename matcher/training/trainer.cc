#include "matcher/training/trainer.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <optional>
#include <sstream>
#include <thread>
#include <ATen/CPUGeneratorImpl.h>
#include <torch/cuda.h>
#include <nlohmann/json.hpp>

#include "matcher/rendering/homography_pairs.h"
#include "matcher/training/losses.h"
#include "matcher/enum_names.h"
#include "matcher/training/partial_training.h"
#include "matcher/rendering/rendered_pairs.h"
#include "matcher/weights.h"

namespace cgmatch {
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};

template <typename T>
void Take(nlohmann::json& j, const char* key, T* value, const std::string& path) {
  if (!j.contains(key)) return;
  try {
    *value = j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw std::invalid_argument(path + ": key '" + key + "' has the wrong type");
  }
  j.erase(key);
}

// A key whose string names an enum value; an unknown name is an error naming the key.
template <typename Enum, typename Parse>
void TakeName(nlohmann::json& j, const char* key, Enum* value, Parse parse, const std::string& path) {
  if (!j.contains(key)) return;
  std::string name;
  Take(j, key, &name, path);
  try {
    *value = parse(name);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": key '" + key + "': " + e.what());
  }
}

constexpr NameTable<TrainedPart> kTrainedParts = {
    {TrainedPart::kAll, "all"}, {TrainedPart::kFine, "fine"}, {TrainedPart::kSubpixel, "subpixel"}};
constexpr NameTable<SubpixelInit> kSubpixelInits = {
    {SubpixelInit::kLoaded, "loaded"}, {SubpixelInit::kRandom, "random"}, {SubpixelInit::kStage1, "stage1"}};

TrainedPart TrainedPartFromString(const std::string& name) { return EnumFromName(name, kTrainedParts, "train_only"); }
SubpixelInit SubpixelInitFromString(const std::string& name) {
  return EnumFromName(name, kSubpixelInits, "subpixel_init");
}

void NoUnknownKeys(const nlohmann::json& j, const std::string& path, const std::string& where) {
  if (!j.empty()) throw std::invalid_argument(path + ": unknown key '" + j.begin().key() + "'" + where);
}

torch::Tensor ToTensor(const cv::Mat& image) {
  return torch::from_blob(const_cast<float*>(image.ptr<float>()), {1, 1, image.rows, image.cols}, torch::kFloat32).clone();
}

// The ground-truth warps run on the CPU (the depth maps live there); points from a model on
// another device go there and back.
PointWarp OnCpu(PointWarp warp) {
  return [warp = std::move(warp)](const torch::Tensor& p) { return warp(p.cpu()).to(p.device()); };
}

CoarseSupervision ToDevice(CoarseSupervision gt, const torch::Device& device) {
  gt.i_ids = gt.i_ids.to(device);
  gt.j_ids = gt.j_ids.to(device);
  gt.matrix = gt.matrix.to(device);
  return gt;
}

std::array<double, 9> ToArray(const cv::Matx33d& m) {
  return {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
}

// Homography pairs, and rendered pairs for a share `rendered_fraction` of the indices
// (chosen by a hash of the index, so any index is the same pair in every run).
class TrainingData {
 public:
  TrainingData(const std::vector<std::string>& photos, const TrainConfig& config, unsigned seed)
      : homographies_(photos, config.data, seed),
        rendered_(homographies_.photos(), config.data, seed),
        fraction_(config.rendered_fraction),
        seed_(seed) {}

  TrainingPair Sample(uint64_t index) const {
    uint64_t z = (static_cast<uint64_t>(seed_) << 32) + index + 0x9E3779B97F4A7C15ull;  // splitmix64
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    const bool rendered = static_cast<double>(z >> 11) * 0x1.0p-53 < fraction_;
    return rendered ? rendered_.Sample(index) : homographies_.Sample(index);
  }

 private:
  HomographyPairSampler homographies_;
  RenderedPairSampler rendered_;
  double fraction_;
  unsigned seed_;
};

double LearningRate(const TrainConfig& c, int step) {
  if (step < c.warmup_steps) return c.learning_rate * (step + 1) / c.warmup_steps;
  const double t = static_cast<double>(step - c.warmup_steps) / std::max(1, c.steps - c.warmup_steps);
  return c.learning_rate * 0.5 * (1 + std::cos(M_PI * std::min(1.0, t)));
}

struct StepResult {
  LossTerms loss;
  double precision = 0, recall = 0, fine_error = 0;
};

// Milliseconds since the previous lap, added to a stage of TrainingStepTimes.
class LapTimer {
 public:
  explicit LapTimer(TrainingStepTimes* times) : times_(times), last_(std::chrono::steady_clock::now()) {}
  void Lap(double TrainingStepTimes::*stage) {
    const auto now = std::chrono::steady_clock::now();
    if (times_) times_->*stage += std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
  }

 private:
  TrainingStepTimes* times_;
  std::chrono::steady_clock::time_point last_;
};

// One pair through the model with its supervision; TrainStep adds the backward pass.
// `seed` draws the refined subset of ground-truth matches (a generator of its own, so that
// pairs can run on several threads).
StepResult RunPair(CgMatchModel& model, const TrainingPair& pair, const TrainConfig& config, uint64_t seed,
                   TrainingStepTimes* times = nullptr) {
  LapTimer timer(times);
  const torch::Device device(config.device);
  const torch::Tensor image0 = ToTensor(pair.image0).to(device), image1 = ToTensor(pair.image1).to(device);
  const auto H = ToArray(pair.H), Hinv = ToArray(pair.H.inv());
  PointWarp forward = [&](const torch::Tensor& p) { return WarpByHomography(p, H); };
  PointWarp backward = [&](const torch::Tensor& p) { return WarpByHomography(p, Hinv); };
  if (pair.depth) {
    forward = [&](const torch::Tensor& p) { return WarpByDepth(p, *pair.depth, false); };
    backward = [&](const torch::Tensor& p) { return WarpByDepth(p, *pair.depth, true); };
  }
  // Supervision on the CPU, then moved to the model's device.
  const int64_t h = pair.image0.rows / 8, w = pair.image0.cols / 8;
  const CoarseSupervision gt_cpu = CoarseGroundTruth(forward, backward, h, w, h, w);
  at::Generator generator = at::make_generator<at::CPUGeneratorImpl>(seed);
  torch::Tensor order = torch::randperm(gt_cpu.i_ids.size(0), generator, torch::TensorOptions().dtype(torch::kLong))
                            .slice(0, 0, config.max_fine_matches);
  const torch::Tensor forced_i = gt_cpu.i_ids.index({order}), forced_j = gt_cpu.j_ids.index({order});
  const torch::Tensor targets = FineStage1Targets(forward, forced_i, forced_j, w, w).to(device);
  const CoarseSupervision gt = ToDevice(gt_cpu, device);
  forward = OnCpu(forward);
  CoarseMatches forced;
  forced.i_ids = forced_i.to(device);
  forced.j_ids = forced_j.to(device);
  forced.b_ids = torch::zeros_like(forced.i_ids);
  ForwardOptions options;
  options.keep_conf_matrix = true;
  options.confidence_maps = config.loss.confidence > 0;
  options.forced_matches = &forced;
  StageTimes stages;
  if (times) options.times = &stages;
  timer.Lap(&TrainingStepTimes::supervision);
  const ModelOutput out = model->forward(image0, image1, options);
  timer.Lap(&TrainingStepTimes::forward);
  if (times) times->forward_stages = stages.ms;
  StepResult r;
  r.loss = ComputeLosses(out, gt, targets, forward, config.loss);
  timer.Lap(&TrainingStepTimes::loss);
  {
    // Coarse precision/recall of the mutual nearest neighbours at the config's threshold.
    torch::NoGradGuard no_grad;
    const auto pred = MutualNearestMatches(out.conf_matrix.detach(), h, w, h, w, model->config().coarse_matching);
    const int64_t n = pred.i_ids.size(0);
    const double correct = n ? gt.matrix.index({pred.i_ids, pred.j_ids}).sum().item<double>() : 0;
    r.precision = n ? correct / n : 0;
    r.recall = gt.i_ids.size(0) ? correct / gt.i_ids.size(0) : 0;
    if (out.fine.mkpts1_f.size(0) > 0) {
      const torch::Tensor err = (forward(out.fine.mkpts0_f.detach()) - out.fine.mkpts1_f.detach()).norm(2, 1);
      r.fine_error = err.index({torch::isfinite(err)}).mean().item<double>();
    }
  }
  timer.Lap(&TrainingStepTimes::metrics);
  return r;
}

// The seed of pair `index` (its subset of refined matches); index = step * pairs_per_step + j.
uint64_t PairSeed(const TrainConfig& config, uint64_t index) { return config.seed * 1000003ull + index; }

// Copies the master's parameters and buffers into a replica (before each parallel step).
void CopyState(CgMatchModel& from, CgMatchModel& to) {
  torch::NoGradGuard no_grad;
  const auto p = from->parameters(), q = to->parameters();
  for (size_t i = 0; i < p.size(); ++i) q[i].copy_(p[i]);
  const auto b = from->buffers(), c = to->buffers();
  for (size_t i = 0; i < b.size(); ++i) c[i].copy_(b[i]);
}

// With train_only fine or subpixel a pair without fine matches has a loss that no trainable
// parameter reaches (its gradient is zero, so there is nothing to do).
void BackwardIfTrainable(const torch::Tensor& loss) {
  if (loss.requires_grad()) loss.backward();
}

// train() for a step; with train_only fine or subpixel the BatchNorms keep their loaded statistics.
void SetTrainingMode(CgMatchModel& model, const TrainConfig& config) {
  model->train();
  if (config.train_only != TrainedPart::kAll) FreezeBatchNormStatistics(*model);
}

// Forward + backward of each pair on its own replica and thread; the master receives the
// mean gradient and the mean BatchNorm statistics (the order of the sums is fixed, so a
// resumed run stays bit-identical).
std::vector<StepResult> RunPairsInParallel(CgMatchModel& master, std::vector<CgMatchModel>& replicas,
                                           const std::vector<TrainingPair>& pairs, const TrainConfig& config,
                                           uint64_t first_index, TrainingStepTimes* times) {
  const size_t k = pairs.size();
  std::vector<StepResult> results(k);
  std::vector<std::exception_ptr> errors(k);
  std::vector<std::thread> threads;
  for (size_t j = 0; j < k; ++j) {
    CopyState(master, replicas[j]);
    threads.emplace_back([&, j] {
      try {
        torch::set_num_threads(1);
        SetTrainingMode(replicas[j], config);
        replicas[j]->zero_grad();
        TrainingStepTimes* own = j == 0 ? times : nullptr;  // One pair's stages (they run side by side).
        results[j] = RunPair(replicas[j], pairs[j], config, PairSeed(config, first_index + j), own);
        LapTimer timer(own);
        BackwardIfTrainable(results[j].loss.total);
        timer.Lap(&TrainingStepTimes::backward);
      } catch (...) {
        errors[j] = std::current_exception();
      }
    });
  }
  for (auto& t : threads) t.join();
  for (const auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  torch::NoGradGuard no_grad;
  std::vector<std::vector<torch::Tensor>> replica_params, replica_buffers;
  for (auto& r : replicas) replica_params.push_back(r->parameters()), replica_buffers.push_back(r->buffers());
  const auto params = master->parameters();
  for (size_t i = 0; i < params.size(); ++i) {
    torch::Tensor sum;
    for (size_t j = 0; j < k; ++j) {
      const torch::Tensor g = replica_params[j][i].grad();
      if (g.defined()) sum = sum.defined() ? sum + g : g.clone();
    }
    params[i].mutable_grad() = sum.defined() ? sum / static_cast<double>(k) : torch::Tensor();
  }
  const auto buffers = master->buffers();
  for (size_t i = 0; i < buffers.size(); ++i) {
    if (!buffers[i].is_floating_point()) {  // num_batches_tracked: the same in every replica.
      buffers[i].copy_(replica_buffers[0][i]);
      continue;
    }
    torch::Tensor sum = replica_buffers[0][i].clone();
    for (size_t j = 1; j < k; ++j) sum += replica_buffers[j][i];
    buffers[i].copy_(sum / static_cast<double>(k));
  }
  return results;
}

// The mean of the pairs' losses and metrics (what the log shows for a step).
StepResult Mean(const std::vector<StepResult>& results) {
  if (results.size() == 1) return results[0];
  StepResult m;
  const double k = static_cast<double>(results.size());
  auto mean = [&](torch::Tensor LossTerms::*term) {
    double sum = 0;
    for (const auto& r : results) sum += (r.loss.*term).item<double>();
    return torch::tensor(sum / k);
  };
  m.loss.total = mean(&LossTerms::total);
  m.loss.coarse = mean(&LossTerms::coarse);
  m.loss.fine = mean(&LossTerms::fine);
  m.loss.subpixel = mean(&LossTerms::subpixel);
  m.loss.confidence = mean(&LossTerms::confidence);
  for (const auto& r : results) {
    m.precision += r.precision / k, m.recall += r.recall / k, m.fine_error += r.fine_error / k;
  }
  return m;
}

// One optimisation step on `pairs` (pair j has index first_index + j): forward, losses,
// backward, clipping, AdamW. One pair runs on the master itself with config.num_threads.
StepResult TrainStep(CgMatchModel& model, std::vector<CgMatchModel>& replicas, torch::optim::AdamW& optimizer,
                     const std::vector<TrainingPair>& pairs, const TrainConfig& config, uint64_t first_index,
                     double lr, TrainingStepTimes* times = nullptr) {
  SetTrainingMode(model, config);
  for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
  StepResult r;
  if (pairs.size() == 1) {
    r = RunPair(model, pairs[0], config, PairSeed(config, first_index), times);
    LapTimer timer(times);
    optimizer.zero_grad();
    BackwardIfTrainable(r.loss.total);
    timer.Lap(&TrainingStepTimes::backward);
  } else {
    r = Mean(RunPairsInParallel(model, replicas, pairs, config, first_index, times));
  }
  LapTimer timer(times);
  if (config.train_only == TrainedPart::kSubpixel) MaskStage1RowsOfTheGradient(model, model->config().fine.local_regress_slicedim);
  torch::nn::utils::clip_grad_norm_(model->parameters(), config.gradient_clip);
  optimizer.step();
  timer.Lap(&TrainingStepTimes::optimizer);
  return r;
}

std::vector<std::string> Photos(const TrainConfig& config) {
  std::vector<std::string> photos;
  for (const auto& dir : config.photo_dirs) {
    for (const auto& p : ListPhotos(dir)) photos.push_back(p);
  }
  return photos;
}

// What a weights file must say for `cgmatch match` to rebuild the trained model.
std::map<std::string, std::string> WeightsMetadata(const TrainConfig& config, int64_t step) {
  std::map<std::string, std::string> metadata{{"config", config.model},
                                              {"attention", ToString(config.attention)},
                                              {"subpixel_window", ToString(config.subpixel_window)},
                                              {"steps", std::to_string(step)}};
  if (config.subpixel_fit) metadata["subpixel"] = ToString(*config.subpixel_fit);
  // Only an ablation's variant is recorded: files of the method's own stay as they were.
  if (config.confidence_variant != ConfidenceVariant::kGlobalMean) {
    metadata["confidence_variant"] = ToString(config.confidence_variant);
  }
  if (config.subpixel_temperature > 0) {
    std::ostringstream t;
    t << config.subpixel_temperature;
    metadata["subpixel_temperature"] = t.str();
  }
  return metadata;
}

// The model of `config`, seeded, with its init weights unless it will be resumed.
CgMatchModel MakeModel(const TrainConfig& config, bool load_init_weights) {
  MatcherConfig model_config = MatcherConfigByName(config.model);
  model_config.confidence.mode = config.attention;
  model_config.confidence.variant = config.confidence_variant;
  model_config.fine.centred_subpixel_window = config.subpixel_window == SubpixelWindow::kCentred;
  if (config.subpixel_temperature > 0) model_config.fine.local_regress_temperature = config.subpixel_temperature;
  torch::manual_seed(config.seed);
  CgMatchModel model(model_config);
  const int64_t slice = model_config.fine.local_regress_slicedim;
  if (!config.init_weights.empty() && load_init_weights) {
    torch::Tensor fresh;
    if (config.subpixel_init == SubpixelInit::kRandom) fresh = SubpixelRows(model, slice);
    LoadWeights(*model, ReadSafetensors(config.init_weights), config.init_weights, false, config.init_skip);
    if (config.subpixel_init == SubpixelInit::kRandom) SetSubpixelRows(model, fresh, slice);
    if (config.subpixel_init == SubpixelInit::kStage1) CopyStage1RowsIntoSubpixel(model, slice);
  }
  if (config.train_only == TrainedPart::kSubpixel) RestrictGradientsToPrefix(model, kSubpixelWeight);
  if (config.train_only == TrainedPart::kFine) RestrictGradientsToPrefix(model, "fine_preprocess.");
  model->to(torch::Device(config.device));
  return model;
}

// Replicas for the pairs of a parallel step (none for one pair per step).
std::vector<CgMatchModel> MakeReplicas(const TrainConfig& config) {
  std::vector<CgMatchModel> replicas;
  if (config.pairs_per_step == 1) return replicas;
  for (int j = 0; j < config.pairs_per_step; ++j) replicas.push_back(MakeModel(config, false));
  return replicas;
}

torch::optim::AdamW MakeOptimizer(CgMatchModel& model, const TrainConfig& config) {
  return torch::optim::AdamW(model->parameters(),
                             torch::optim::AdamWOptions(config.learning_rate).weight_decay(config.weight_decay));
}

// The index of the first pair of `step`; its pairs are FirstIndex .. FirstIndex + pairs_per_step - 1.
uint64_t FirstIndex(const TrainConfig& config, int step) {
  return static_cast<uint64_t>(step) * static_cast<uint64_t>(config.pairs_per_step);
}

std::vector<TrainingPair> SamplePairs(const TrainingData& data, const TrainConfig& config, int step) {
  std::vector<TrainingPair> pairs;
  for (int j = 0; j < config.pairs_per_step; ++j) pairs.push_back(data.Sample(FirstIndex(config, step) + j));
  return pairs;
}

}  // namespace

double TrainingStepTimes::Total() const {
  return supervision + forward + loss + metrics + backward + optimizer;
}

std::vector<TrainingStepTimes> TimeTrainingSteps(const TrainConfig& config, int warmup, int steps) {
  config.Check();
  if (warmup < 0 || steps < 1) throw std::invalid_argument("TimeTrainingSteps: warmup >= 0 and steps >= 1");
  if (config.num_threads > 0) torch::set_num_threads(config.num_threads);
  const TrainingData data(Photos(config), config, config.seed);
  CgMatchModel model = MakeModel(config, true);
  std::vector<CgMatchModel> replicas = MakeReplicas(config);
  torch::optim::AdamW optimizer = MakeOptimizer(model, config);
  std::vector<TrainingStepTimes> times;
  for (int step = 0; step < warmup + steps; ++step) {
    TrainingStepTimes t;
    auto t0 = std::chrono::steady_clock::now();
    const std::vector<TrainingPair> pairs = SamplePairs(data, config, step);
    t.data = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    t0 = std::chrono::steady_clock::now();
    TrainStep(model, replicas, optimizer, pairs, config, FirstIndex(config, step), LearningRate(config, step), &t);
    t.step_wall = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (step >= warmup) times.push_back(t);
  }
  return times;
}

void TrainConfig::Check() const {
  MatcherConfigByName(model);
  if (!(subpixel_temperature >= 0)) throw std::invalid_argument("train config: subpixel_temperature must be >= 0");
  data.Check();
  if (photo_dirs.empty()) throw std::invalid_argument("train config: photo_dirs is empty");
  if (!init_skip.empty() && init_weights.empty()) throw std::invalid_argument("train config: init_skip needs init_weights");
  if (train_only != TrainedPart::kAll && init_weights.empty()) {
    throw std::invalid_argument("train config: train_only " + ToString(train_only) + " needs init_weights");
  }
  if (train_only == TrainedPart::kSubpixel && weight_decay != 0) {
    // Decay would shrink the frozen stage-1 rows of the same tensor.
    throw std::invalid_argument("train config: train_only subpixel needs weight_decay 0");
  }
  if (subpixel_init != SubpixelInit::kLoaded && (train_only == TrainedPart::kAll || init_weights.empty())) {
    throw std::invalid_argument("train config: subpixel_init " + ToString(subpixel_init) +
                                " needs train_only fine or subpixel");
  }
  if (steps < 1 || warmup_steps < 0 || checkpoint_every < 1 || validate_every < 1 || validation_pairs < 0) {
    throw std::invalid_argument("train config: steps, checkpoint_every, validate_every must be >= 1");
  }
  if (!(rendered_fraction >= 0 && rendered_fraction <= 1)) {
    throw std::invalid_argument("train config: rendered_fraction must be in [0, 1]");
  }
  if (pairs_per_step < 1 || pairs_per_step > 16) throw std::invalid_argument("train config: pairs_per_step must be in [1, 16]");
  if (!(learning_rate > 0) || weight_decay < 0 || !(gradient_clip > 0) || max_fine_matches < 1) {
    throw std::invalid_argument("train config: learning_rate, gradient_clip, max_fine_matches must be > 0");
  }
  std::optional<torch::Device> parsed;
  try {
    parsed = torch::Device(device);
  } catch (const c10::Error&) {
    throw std::invalid_argument("train config: device must be cpu, cuda or cuda:N, not '" + device + "'");
  }
  if (parsed->is_cuda() && !torch::cuda::is_available()) {
    throw std::invalid_argument("train config: device " + device +
                                " needs a CUDA-enabled libtorch and a GPU; this build has none (configure with "
                                "-DTorch_DIR=<a CUDA libtorch>/share/cmake/Torch)");
  }
  if (!parsed->is_cpu() && !parsed->is_cuda()) {
    throw std::invalid_argument("train config: device must be cpu, cuda or cuda:N, not '" + device + "'");
  }
}

std::string ToString(TrainedPart part) { return EnumName(part, kTrainedParts); }
std::string ToString(SubpixelInit init) { return EnumName(init, kSubpixelInits); }

TrainConfig ReadTrainConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open train config");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) throw std::invalid_argument(path + ": the config must be a JSON object");
  TrainConfig c;
  Take(j, "model", &c.model, path);
  TakeName(j, "attention", &c.attention, AttentionModeFromString, path);
  TakeName(j, "confidence_variant", &c.confidence_variant, ConfidenceVariantFromString, path);
  TakeName(j, "subpixel_window", &c.subpixel_window, SubpixelWindowFromString, path);
  Take(j, "subpixel_temperature", &c.subpixel_temperature, path);
  if (j.contains("subpixel_fit")) {
    c.subpixel_fit.emplace();
    TakeName(j, "subpixel_fit", &*c.subpixel_fit, SubpixelFitFromString, path);
  }
  Take(j, "photo_dirs", &c.photo_dirs, path);
  Take(j, "init_weights", &c.init_weights, path);
  Take(j, "init_skip", &c.init_skip, path);
  TakeName(j, "train_only", &c.train_only, TrainedPartFromString, path);
  TakeName(j, "subpixel_init", &c.subpixel_init, SubpixelInitFromString, path);
  Take(j, "rendered_fraction", &c.rendered_fraction, path);
  Take(j, "steps", &c.steps, path);
  Take(j, "learning_rate", &c.learning_rate, path);
  Take(j, "weight_decay", &c.weight_decay, path);
  Take(j, "warmup_steps", &c.warmup_steps, path);
  Take(j, "gradient_clip", &c.gradient_clip, path);
  Take(j, "max_fine_matches", &c.max_fine_matches, path);
  Take(j, "checkpoint_every", &c.checkpoint_every, path);
  Take(j, "validate_every", &c.validate_every, path);
  Take(j, "validation_pairs", &c.validation_pairs, path);
  Take(j, "validation_homography_dataset", &c.validation_homography_dataset, path);
  Take(j, "num_threads", &c.num_threads, path);
  Take(j, "device", &c.device, path);
  Take(j, "pairs_per_step", &c.pairs_per_step, path);
  Take(j, "seed", &c.seed, path);
  if (j.contains("loss")) {
    nlohmann::json l = j["loss"];
    j.erase("loss");
    Take(l, "coarse", &c.loss.coarse, path);
    Take(l, "fine", &c.loss.fine, path);
    Take(l, "subpixel", &c.loss.subpixel, path);
    Take(l, "confidence", &c.loss.confidence, path);
    NoUnknownKeys(l, path, " in 'loss'");
  }
  if (j.contains("data")) {
    nlohmann::json d = j["data"];
    j.erase("data");
    Take(d, "width", &c.data.width, path);
    Take(d, "height", &c.data.height, path);
    Take(d, "max_rotation_deg", &c.data.max_rotation_deg, path);
    Take(d, "min_scale", &c.data.min_scale, path);
    Take(d, "max_scale", &c.data.max_scale, path);
    Take(d, "max_shear", &c.data.max_shear, path);
    Take(d, "max_perspective", &c.data.max_perspective, path);
    Take(d, "max_translation", &c.data.max_translation, path);
    Take(d, "max_tilt", &c.data.max_tilt, path);
    Take(d, "warp_supersampling", &c.data.warp_supersampling, path);
    Take(d, "indoor_fraction", &c.data.indoor_fraction, path);
    NoUnknownKeys(d, path, " in 'data'");
  }
  NoUnknownKeys(j, path, "");
  c.Check();
  return c;
}

Trainer::Trainer(TrainConfig config, std::string output_path)
    : config_(std::move(config)), output_path_(std::move(output_path)) {
  config_.Check();
}

void Trainer::RequestStop() { g_stop = true; }

void Trainer::Run(bool resume, const std::function<void(const TrainProgress&)>& progress, int stop_at) {
  if (config_.num_threads > 0) torch::set_num_threads(config_.num_threads);
  fs::create_directories(output_path_);
  const std::vector<std::string> photos = Photos(config_);
  const TrainingData training_data(photos, config_, config_.seed);
  const TrainingData validation(photos, config_, config_.seed + 1000003);
  CgMatchModel model = MakeModel(config_, !resume);
  torch::optim::AdamW optimizer = MakeOptimizer(model, config_);
  const std::string checkpoint = (fs::path(output_path_) / "checkpoint.pt").string();
  int start = 0;
  if (resume) {
    if (!fs::exists(checkpoint)) throw std::runtime_error(checkpoint + ": no checkpoint to resume from");
    torch::serialize::InputArchive archive;
    archive.load_from(checkpoint, torch::Device(config_.device));
    model->load(archive);
    torch::serialize::InputArchive opt_archive;
    archive.read("optimizer", opt_archive);
    optimizer.load(opt_archive);
    torch::Tensor step;
    archive.read("step", step);
    start = static_cast<int>(step.item<int64_t>());
  }
  auto save = [&](int step) {
    torch::serialize::OutputArchive archive;
    model->save(archive);
    torch::serialize::OutputArchive opt_archive;
    optimizer.save(opt_archive);
    archive.write("optimizer", opt_archive);
    archive.write("step", torch::tensor(static_cast<int64_t>(step)));
    archive.save_to(checkpoint + ".tmp");
    fs::rename(checkpoint + ".tmp", checkpoint);  // Never a half-written checkpoint.
    // The weights alone, loadable by `cgmatch match --weights` while training goes on.
    SaveWeights(*model, (fs::path(output_path_) / "latest.safetensors").string(),
                WeightsMetadata(config_, step));
  };
  const std::string log_path = (fs::path(output_path_) / "log.csv").string();
  const bool new_log = !resume || !fs::exists(log_path);
  std::ofstream log(log_path, new_log ? std::ios::trunc : std::ios::app);
  if (new_log) log << "step,kind,lr,loss,coarse,fine,subpixel,confidence,precision,recall,fine_error_px,seconds\n";
  const auto t0 = std::chrono::steady_clock::now();
  auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  auto write = [&](int step, const char* kind, double lr, const StepResult& r) {
    log << step << ',' << kind << ',' << lr << ',' << r.loss.total.item<double>() << ',' << r.loss.coarse.item<double>()
        << ',' << r.loss.fine.item<double>() << ',' << r.loss.subpixel.item<double>() << ','
        << r.loss.confidence.item<double>() << ',' << r.precision << ',' << r.recall << ',' << r.fine_error << ','
        << seconds() << '\n';
    log.flush();
  };
  const std::string real_log_path = (fs::path(output_path_) / "real_validation.csv").string();
  if (!resume) fs::remove(real_log_path);  // A fresh run starts a fresh log, as log.csv.
  auto validate_real = [&](int step) {
    const std::string weights = (fs::path(output_path_) / "validation.safetensors").string();
    SaveWeights(*model, weights, WeightsMetadata(config_, step));
    // The hook is any benchmark and may draw from (or seed) torch's generator; training must
    // not see it.
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    const torch::Tensor state = generator.get_state();
    const std::string row = real_validation_.run(weights);
    generator.set_state(state);
    const bool new_file = !fs::exists(real_log_path);
    std::ofstream real_log(real_log_path, std::ios::app);
    if (new_file) real_log << "step," << real_validation_.columns << '\n';
    real_log << step << ',' << row << '\n';
    if (!real_log) throw std::runtime_error(real_log_path + ": cannot write");
  };
  // The next step's pairs are generated on a second thread while the network trains on
  // these (pairs depend on their index alone, so the order of work changes nothing).
  auto prefetch = [&](int step) {
    return std::async(std::launch::async, [this, &training_data, step] { return SamplePairs(training_data, config_, step); });
  };
  std::vector<CgMatchModel> replicas = MakeReplicas(config_);
  std::future<std::vector<TrainingPair>> next;
  if (start < config_.steps) next = prefetch(start);
  for (int step = start; step < config_.steps; ++step) {
    // The data and the fine subset of step k depend on k alone: resuming repeats nothing.
    const double lr = LearningRate(config_, step);
    const std::vector<TrainingPair> pairs = next.get();
    if (step + 1 < config_.steps) next = prefetch(step + 1);
    const StepResult r = TrainStep(model, replicas, optimizer, pairs, config_, FirstIndex(config_, step), lr);
    write(step + 1, "train", lr, r);
    if (progress) progress({step + 1, r.loss.total.item<double>()});
    const bool last = step + 1 == config_.steps;
    if ((step + 1) % config_.validate_every == 0 || last) {
      torch::NoGradGuard no_grad;
      model->eval();
      for (int k = 0; k < config_.validation_pairs; ++k) {
        write(step + 1, "val", lr, RunPair(model, validation.Sample(static_cast<uint64_t>(k)), config_, k));
      }
      if (real_validation_.run) validate_real(step + 1);
    }
    const bool stop = g_stop || step + 1 == stop_at;
    if ((step + 1) % config_.checkpoint_every == 0 || last || stop) save(step + 1);
    if (stop) {
      if (next.valid()) next.wait();  // The prefetch thread reads `training_data`.
      return;
    }
  }
  SaveWeights(*model, (fs::path(output_path_) / "final.safetensors").string(),
              WeightsMetadata(config_, config_.steps));
}

}  // namespace cgmatch
