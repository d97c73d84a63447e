// Flags of the commands that run a MatchImportJob (import-matches now, match later):
// quantization, resume/overwrite and failure policy.
#pragma once

#include <signal.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include "db_io/match_import_job.h"
#include "plugin/new_database_guard.h"
#include "plugin/progress_bar.h"

namespace cgmatch {

inline void AddMatchJobFlags(CLI::App* cmd, MatchImportOptions* options) {
  cmd->add_option("--cell_size", options->quantizer.cell_size, "Quantization cell (px)")->capture_default_str();
  cmd->add_option("--max_error", options->quantizer.max_error, "Sub-bin size and re-assignment radius (px)")
      ->capture_default_str();
  cmd->add_option("--max_keypoints", options->quantizer.max_keypoints, "Keypoints kept per image (0: all)")
      ->capture_default_str();
  cmd->add_flag("--resume", options->resume, "Continue an interrupted job with the same pairs and options");
  cmd->add_flag("--overwrite", options->overwrite, "Replace keypoints (and their matches) of images that have them");
  cmd->add_flag("--skip_failed_pairs", options->skip_failed_pairs, "Report pairs that cannot be matched and go on");
}

// Runs the job with a progress bar and warnings on stderr. CGMATCH_TEST_KILL_AFTER_PAIRS=N
// makes the process SIGKILL itself after N pairs of this run: the crash-and-resume tests use
// it to stop at an exact point without any cleanup code running.
inline MatchImportStats RunMatchJob(MatchImportJob& job, MatchSource& source) {
  ProgressBar bar("matching", "pairs");
  long kill_after = -1;
  if (const char* env = std::getenv("CGMATCH_TEST_KILL_AFTER_PAIRS")) kill_after = std::atol(env);
  long calls = -1;
  const auto stats = job.Run(
      source,
      [&](size_t done, size_t total) {
        bar.Update(done, total);
        if (++calls == kill_after) raise(SIGKILL);
      },
      [&](const std::string& warning) { std::fprintf(stderr, "\ncgmatch: warning: %s\n", warning.c_str()); });
  bar.Finish();
  return stats;
}

inline void PrintStats(const MatchImportStats& stats) {
  std::printf("pairs: %zu (%zu resumed, %zu failed), images written: %zu, matches written: %zu\n", stats.num_pairs,
              stats.num_pairs_resumed, stats.num_pairs_failed, stats.num_images_written, stats.num_matches_written);
}

}  // namespace cgmatch
