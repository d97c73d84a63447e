// `cgmatch train`: AdamW with warm-up + cosine decay, gradient clipping, deterministic
// data (pair k of a seed is always the same), checkpoints every N steps and on
// SIGINT/SIGTERM, exact resume, a CSV log and periodic validation on a fixed set.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "matcher/training/train_config.h"

namespace cgmatch {

struct TrainProgress {
  int step = 0;
  double loss = 0;
};

// Milliseconds of one training step by stage. `data` (generating the pair) runs on a
// second thread during training, overlapped with the step; the others are the step.
struct TrainingStepTimes {
  double data = 0, supervision = 0, forward = 0, loss = 0, metrics = 0, backward = 0, optimizer = 0;
  std::map<std::string, double> forward_stages;  // `forward` by model stage (backbone, transformer, ...).
  double step_wall = 0;  // The whole step (all its pairs), measured by TimeTrainingSteps.
  double Total() const;  // The stages above without `data` (one pair's, when pairs run side by side).
};

// Runs warmup + steps optimisation steps of `config` from its init weights on its own
// training pairs (nothing is written) and returns the timed ones: `cgmatch bench --train_config`.
std::vector<TrainingStepTimes> TimeTrainingSteps(const TrainConfig& config, int warmup, int steps);

// Validation on real images, run after each validation on generated pairs. The trainer writes
// the model of that step to RUN/validation.safetensors, calls `run` with that path, and appends
// "step,<row>" to RUN/real_validation.csv under the header "step,<columns>". The benchmark
// lives outside matcher/ (the command line wires graf's: TrainConfig::validation_homography_dataset);
// it may load the file with its own Matcher. Torch's global random state is restored after
// it, so a run with this validation trains exactly as one without.
struct RealImageValidation {
  std::string columns;                                        // e.g. "mma1,mma3".
  std::function<std::string(const std::string& weights)> run;  // One CSV row for those columns.
};

class Trainer {
 public:
  Trainer(TrainConfig config, std::string output_path);
  void SetRealImageValidation(RealImageValidation validation) { real_validation_ = std::move(validation); }
  // Trains from the checkpoint in output_path when resume is true (an error if there is
  // none). Returns when done or, after a checkpoint, once RequestStop() was called.
  // stop_at > 0 stops after that step (with a checkpoint), as a signal would.
  void Run(bool resume, const std::function<void(const TrainProgress&)>& progress = {}, int stop_at = -1);
  static void RequestStop();

 private:
  TrainConfig config_;
  std::string output_path_;
  RealImageValidation real_validation_;
};

}  // namespace cgmatch
