// The command line's side of StepCallbacks: a progress bar per stage on stderr, warnings as
// one line each. CGMATCH_TEST_KILL_AFTER_PAIRS=N makes the process SIGKILL itself after N
// "matching" progress calls: the crash-and-resume tests use it to stop at an exact point
// without any cleanup code running.
#pragma once

#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>

#include "plugin/pipeline.h"
#include "plugin/progress_bar.h"

namespace cgmatch {

class CliProgress {
 public:
  CliProgress() {
    if (const char* env = std::getenv("CGMATCH_TEST_KILL_AFTER_PAIRS")) kill_after_ = std::atol(env);
  }
  StepCallbacks Callbacks() {
    StepCallbacks callbacks;
    callbacks.progress = [this](const std::string& stage, size_t done, size_t total) {
      auto& bar = bars_[stage];
      if (!bar) bar = std::make_unique<ProgressBar>(stage, stage == "localizing" ? "queries"
                                                               : stage == "matching" ? "pairs"
                                                                                     : "images");
      bar->Update(done, total);
      if (stage == "matching" && ++matching_calls_ == kill_after_) raise(SIGKILL);
    };
    callbacks.warn = [](const std::string& warning) { std::fprintf(stderr, "\ncgmatch: warning: %s\n", warning.c_str()); };
    return callbacks;
  }
  void Finish() {
    for (auto& [stage, bar] : bars_) bar->Finish();
  }

 private:
  std::map<std::string, std::unique_ptr<ProgressBar>> bars_;
  long kill_after_ = -1;
  long matching_calls_ = -1;
};

}  // namespace cgmatch
