// `cgmatch train`: AdamW with warm-up + cosine decay, gradient clipping, deterministic
// data (pair k of a seed is always the same), checkpoints every N steps and on
// SIGINT/SIGTERM, exact resume, a CSV log and periodic validation on a fixed set.
#pragma once

#include <string>
#include <vector>

#include <functional>

#include "matcher/training/train_config.h"

namespace cgmatch {

struct TrainProgress {
  int step = 0;
  double loss = 0;
};

class Trainer {
 public:
  Trainer(TrainConfig config, std::string output_path);
  // Trains from the checkpoint in output_path when resume is true (an error if there is
  // none). Returns when done or when stop_requested() turns true (after a checkpoint).
  // stop_at > 0 stops after that step (with a checkpoint), as a signal would.
  void Run(bool resume, const std::function<void(const TrainProgress&)>& progress = {}, int stop_at = -1);
  static void RequestStop();

 private:
  TrainConfig config_;
  std::string output_path_;
};

}  // namespace cgmatch
