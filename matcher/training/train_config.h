// Everything `cgmatch train` reads from its JSON config, with the defaults in one place.
// No torch or OpenCV here, so the command line includes it freely.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "matcher/config.h"
#include "matcher/rendering/homography_pair_options.h"

namespace cgmatch {

struct LossWeights {
  double coarse = 1.0;
  double fine = 1.0;
  double subpixel = 1.0;
  double confidence = 1.0;  // β; 0 disables L_m.
  double focal_alpha = 0.25;
  double focal_gamma = 2.0;
};

// What learns (train config `train_only`): everything; the fine FPN alone; or the stage-2
// features alone (weight_decay 0) — everything else and the BatchNorm statistics frozen
// (matcher/training/partial_training.h; both need init_weights).
enum class TrainedPart { kAll, kFine, kSubpixel };

// Where the stage-2 features start when only they (or the fine FPN) learn (`subpixel_init`):
// as loaded; from a fresh init; or from copies of stage-1 channels — instead of loaded ones
// that may have collapsed.
enum class SubpixelInit { kLoaded, kRandom, kStage1 };

struct TrainConfig {
  std::string model = "cgmatch_tiny";   // MatcherConfigByName.
  AttentionMode attention = AttentionMode::kCga;  // `attention`: eloftr, bias, value, cga (overrides the model's).
  // `confidence_variant`: the ablation's confidence maps (docs/method.md §2); the method's global
  // mean unless an ablation run names another. Recorded in the weights' metadata.
  ConfidenceVariant confidence_variant = ConfidenceVariant::kGlobalMean;
  SubpixelWindow subpixel_window = SubpixelWindow::kEloftr;  // `subpixel_window`: eloftr, centred.
  // Stage-2 softmax temperature; 0: the model config's (ELoFTR's 10). Lower makes a model
  // whose stage-2 features are still small (one trained with ELoFTR's window) learn faster.
  double subpixel_temperature = 0;
  // The sub-pixel fit written into the weights' metadata ("subpixel": what `cgmatch match`
  // uses by default): unset (no key: the expectation), "expectation" or "quadratic". Training
  // is the same either way (L_s supervises the expectation); the real-image validation
  // measures and final.safetensors ships the fit named here.
  std::optional<SubpixelFit> subpixel_fit;
  std::vector<std::string> photo_dirs;  // Folders of training photos.
  std::string init_weights;             // Start from these weights (safetensors) instead of random.
  std::vector<std::string> init_skip;   // Name prefixes left at random init (modules resized since).
  TrainedPart train_only = TrainedPart::kAll;           // `train_only`: all, fine, subpixel.
  SubpixelInit subpixel_init = SubpixelInit::kLoaded;  // `subpixel_init`: loaded, random, stage1.
  double rendered_fraction = 0;         // Share of steps on rendered 3D scenes; the rest are homographies.
  HomographyPairOptions data;
  LossWeights loss;
  int steps = 20000;
  double learning_rate = 2e-3;
  double weight_decay = 0.01;
  int warmup_steps = 300;
  double gradient_clip = 1.0;
  int max_fine_matches = 256;   // GT coarse matches refined per pair (a random subset).
  int checkpoint_every = 100;
  int validate_every = 500;
  int validation_pairs = 16;
  // An Oxford-style sequence (img1.png.., H1to2p..) on which `cgmatch train` measures MMA and
  // corner AUC at every validation (RUN/real_validation.csv; see RealImageValidation). Empty: none.
  std::string validation_homography_dataset;
  int num_threads = 0;          // Torch threads; 0: torch's default.
  // Where the model trains: "cpu", or "cuda" / "cuda:N" with a CUDA-enabled libtorch (the
  // build takes any libtorch through Torch_DIR). Pairs and their supervision are generated on
  // the CPU and moved; weights files are written from CPU copies.
  std::string device = "cpu";
  // Pairs per optimisation step. Above 1, each pair runs on its own replica of the model and
  // its own thread with one torch thread (data parallelism: on 2 cores two single-threaded
  // pairs beat one pair on two threads); the gradients are averaged in a fixed order.
  int pairs_per_step = 1;
  unsigned seed = 0;
  void Check() const;
};

std::string ToString(TrainedPart part);
std::string ToString(SubpixelInit init);

// Parses the JSON config; unknown keys and wrong types are errors naming the key.
TrainConfig ReadTrainConfig(const std::string& path);

}  // namespace cgmatch
