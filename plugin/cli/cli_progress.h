// The command line's side of StepCallbacks: a progress bar per stage on stderr, warnings as
// one line each.
#pragma once

#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "plugin/pipeline.h"
#include "plugin/cli/progress_bar.h"

namespace cgmatch {

class CliProgress {
 public:
  // Called with the count of "matching" and "scoring pairs" progress calls so far, after
  // each: the crash tests' executable (tests/killable_main.cc) stops itself there. Unset in
  // `cgmatch`.
  static void SetMatchingHook(std::function<void(long)> hook) { MatchingHook() = std::move(hook); }

  // Without bars: an MPI rank other than 0 (rank 0 shows the job's progress).
  explicit CliProgress(bool show_bars = true) : show_bars_(show_bars) {}

  StepCallbacks Callbacks() {
    StepCallbacks callbacks;
    callbacks.progress = [this](PipelineStage stage, size_t done, size_t total) {
      const bool counted = stage == PipelineStage::kMatching || stage == PipelineStage::kScoringPairs ||
                           stage == PipelineStage::kDescribingImages;
      if (counted && MatchingHook()) MatchingHook()(++matching_calls_);
      if (!show_bars_) return;
      auto& bar = bars_[stage];
      if (!bar) {
        bar = std::make_unique<ProgressBar>(ToString(stage), stage == PipelineStage::kLocalizing ? "queries"
                                                             : stage == PipelineStage::kMatching || stage == PipelineStage::kScoringPairs ? "pairs"
                                                                                                  : "images");
      }
      bar->Update(done, total);
    };
    callbacks.warn = [](const std::string& warning) { std::fprintf(stderr, "\ncgmatch: warning: %s\n", warning.c_str()); };
    return callbacks;
  }
  void Finish() {
    for (auto& [stage, bar] : bars_) bar->Finish();
  }

 private:
  bool show_bars_;
  std::map<PipelineStage, std::unique_ptr<ProgressBar>> bars_;
  long matching_calls_ = -1;  // The first call reports 0 done.
  static std::function<void(long)>& MatchingHook() {
    static std::function<void(long)> hook;
    return hook;
  }
};

// A library step run with the command line's progress bars and warnings:
// `const auto result = WithCliProgress([&](const StepCallbacks& c) { return Step(options, c); });`
template <typename Step>
auto WithCliProgress(const Step& step) {
  CliProgress progress;
  auto result = step(progress.Callbacks());
  progress.Finish();
  return result;
}

}  // namespace cgmatch
