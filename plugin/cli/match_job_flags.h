// Flags of the commands that run a MatchImportJob (import-matches and match):
// quantization, resume/overwrite and failure policy.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "db_io/match_import_job.h"
#include "plugin/new_database_guard.h"
#include "plugin/refinement_evidence.h"
#include "plugin/cli/cli_progress.h"

namespace cgmatch {

inline void AddMatchJobFlags(CLI::App* cmd, MatchImportOptions* options) {
  auto* cell = cmd->add_option("--cell_size", options->quantizer.cell_size, "Quantization cell (px), hloc's cell_size")
                   ->capture_default_str();
  auto* error = cmd->add_option("--max_error", options->quantizer.max_error,
                                "Sub-bin spacing and re-assignment radius (px), hloc's max_error")
                    ->capture_default_str();
  cmd->add_option_function<std::string>(
         "--quantization",
         [options](const std::string& name) { options->quantizer.rule = ParseQuantizationRule(name); },
         "hloc (default: exactly hloc's match_dense) or centroid (keypoints at their matches' weighted centre: "
         "lower reprojection error, docs/quantization.md)")
      ->check(CLI::IsMember({"hloc", "centroid"}));
  std::vector<std::string> presets;
  std::string described;
  for (const auto& p : QuantizerPresets()) {
    presets.push_back(p.name);
    described += (described.empty() ? "" : ", ") + p.name + " (" + std::to_string(static_cast<int>(p.cell_size)) +
                 "/" + std::to_string(static_cast<int>(p.max_error)) + ")";
  }
  cmd->add_option_function<std::string>(
         "--preset",
         [options](const std::string& name) {
           const QuantizerPreset& preset = FindQuantizerPreset(name);
           options->quantizer.cell_size = preset.cell_size;
           options->quantizer.max_error = preset.max_error;
         },
         "hloc's match_dense preset by name, cell_size/max_error: " + described)
      ->check(CLI::IsMember(presets))
      ->excludes(cell)
      ->excludes(error);
  cmd->add_option("--max_keypoints", options->quantizer.max_keypoints, "Keypoints kept per image (0: all)")
      ->capture_default_str();
  cmd->add_flag("--resume", options->resume, "Continue an interrupted job with the same pairs and options");
  cmd->add_flag("--overwrite", options->overwrite, "Replace keypoints (and their matches) of images that have them");
  cmd->add_flag("--skip_failed_pairs", options->skip_failed_pairs, "Report pairs that cannot be matched and go on");
  auto* refine = cmd->add_flag("--refine_keypoints", options->refine_keypoints,
                "After the last pair, move each quantized keypoint (within max_error) to where the raw matches of its "
                "tracks agree; ids and matches unchanged (docs/quantization.md)");
  cmd->add_option("--refine_iterations", options->refinement.iterations,
                  "Track-consistency iterations of --refine_keypoints (0: each keypoint at its matches' weighted mean)")
      ->capture_default_str()
      ->needs(refine);
  cmd->add_option_function<double>(
         "--refine_epipolar_px",
         [options](double px) { options->refinement.evidence = RefinementEvidence(px); },
         "Raw matches farther (px) from their pair's epipolar geometry (COLMAP's LO-RANSAC) give --refine_keypoints "
         "no evidence; 0: every raw match [" + CLI::detail::to_string(kDefaultRefineEpipolarPx) + "]")
      ->needs(refine);
}

// Runs `run(progress, warn)` — MatchImportJob::Run or ImportHlocFiles — with the command
// line's progress bar and warnings (plugin/cli/cli_progress.h).
template <typename Run>
MatchImportStats RunWithProgress(const Run& run) {
  CliProgress cli;
  const StepCallbacks callbacks = cli.Callbacks();
  const std::function<void(size_t, size_t)> progress = [&](size_t done, size_t total) {
    callbacks.progress(PipelineStage::kMatching, done, total);
  };
  const MatchImportStats stats = run(progress, callbacks.warn);
  cli.Finish();
  return stats;
}

inline MatchImportStats RunMatchJob(MatchImportJob& job, MatchSource& source) {
  return RunWithProgress([&](const auto& progress, const auto& warn) { return job.Run(source, progress, warn); });
}

inline void PrintStats(const MatchImportStats& stats) {
  std::printf("pairs: %zu (%zu resumed, %zu failed), images written: %zu, matches written: %zu\n", stats.num_pairs,
              stats.num_pairs_resumed, stats.num_pairs_failed, stats.num_images_written, stats.num_matches_written);
  if (stats.num_raw_matches_seen_as_evidence > 0) {
    std::printf("refinement evidence: %zu of %zu raw matches of this run's pairs (the rest disagree with their "
                "pair's epipolar geometry)\n",
                stats.num_raw_matches_kept_as_evidence, stats.num_raw_matches_seen_as_evidence);
  }
  if (stats.refined) {
    const KeypointRefinementStats& r = stats.refinement;
    std::printf("keypoints refined: %zu of %zu (those with observations), mean shift %.3f px, "
                "track disagreement %.2f -> %.2f px (median)\n",
                r.num_keypoints_observed, r.num_keypoints, r.mean_shift_px, r.median_disagreement_before_px,
                r.median_disagreement_after_px);
  }
}

}  // namespace cgmatch
