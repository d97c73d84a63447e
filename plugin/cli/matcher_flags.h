// Flags that configure the network, shared by match, match-pair and bench.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <string>

#include "matcher/config.h"
#include "matcher/matcher.h"
#include "plugin/pipeline.h"

namespace cgmatch {

inline void AddMatcherFlags(CLI::App* cmd, MatcherOptions* options) {
  std::string names;
  for (const auto& name : MatcherConfigNames()) names += (names.empty() ? "" : ", ") + name;
  cmd->add_option("--config", options->config,
                  "One of " + names + " (default: the one the weights were trained for, else cgmatch_tiny)");
  cmd->add_option("--weights", options->weights, "safetensors weights (default: weights/cgmatch_tiny.safetensors)");
  cmd->add_option("--resize_max", options->resize_max, "Longest side fed to the network (0: no limit)")
      ->capture_default_str();
  // Torch's thread pool is the process's, not one Matcher's: the flag sets it when parsed.
  cmd->add_option_function<int>(
         "--num_threads", [](const int& n) { if (n > 0) SetTorchThreads(n); },
         "Torch threads (0: torch's default)")
      ->check(CLI::NonNegativeNumber)
      ->default_str("0");
  cmd->add_option("--match_threshold", options->threshold, "Coarse threshold (< 0: the config's)");
  cmd->add_option("--min_fine_confidence", options->min_fine_confidence,
                  "Drop matches whose stage-1 peak (fine dual-softmax, 0..1) is below this (0: keep all, as ELoFTR)");
  cmd->add_option("--max_num_matches", options->max_matches, "Cap on coarse matches (< 0: the config's)");
  cmd->add_option_function<std::string>(
         "--subpixel", [options](const std::string& name) { options->subpixel = SubpixelFitFromString(name); },
                  "Sub-pixel offsets: expectation (ELoFTR's stage 2) or quadratic (parabola through the stage-1 "
                  "similarity; default: the weights' metadata, else expectation)")
      ->check(CLI::IsMember({"expectation", "quadratic"}));
  cmd->add_option_function<std::string>(
         "--refinement", [options](const std::string& name) { options->refinement = RefinementFromString(name); },
                  "After the network: patch (Lucas-Kanade on the intensities around each match, local affine "
                  "motion from the neighbouring matches) or none (default: the weights' metadata, else none; with --method "
                  "sift, patch refines SIFT's matches, each with its keypoints' scale and orientation change)")
      ->check(CLI::IsMember({"none", "patch"}));
  cmd->add_option("--rotations", options->rotations,
                  "Clockwise rotations of the second image tried per pair (multiples of 90, e.g. 0,180 for "
                  "upside-down views); see --rotation_choice")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option_function<std::string>(
         "--rotation_choice",
         [options](const std::string& name) { options->rotation_choice = RotationChoiceFromString(name); },
         "With several --rotations: matches (every turn matched, the most matches win) or covisibility (every "
         "turn scored from the confidence maps, only the best scored one matched: one match per pair)")
      ->check(CLI::IsMember({"matches", "covisibility"}))
      ->default_str(RotationChoiceName(options->rotation_choice));
  cmd->add_option_function<std::vector<double>>(
         "--scale_search", [options](const std::vector<double>& f) { options->scale_search = f; },
         "Downscale factors tried per pair (e.g. 1.4,2): each pair is also matched with the first, then the "
         "second image at 1/F of its size, and the candidate with the most matches wins; for scale changes past "
         "about 1.5, run only for pairs whose matches look off scale (1: off; default: the weights' metadata, else off)")
      ->delimiter(',')
      ->check(CLI::Range(1.0, 8.0));
  cmd->add_flag("--scale_search_every_pair", options->scale_search_every_pair,
                "Run the scale search on every pair, not only on pairs whose matches look off scale");
}

// Fills in the default weights; random weights only for configs without shipped ones.
// The shipped weights where none are given, warning on stderr when there are none.
inline MatcherOptions ResolveMatcherOptions(MatcherOptions options) {
  StepCallbacks callbacks;
  callbacks.warn = [](const std::string& warning) { std::fprintf(stderr, "cgmatch: warning: %s\n", warning.c_str()); };
  return WithShippedWeights(std::move(options), callbacks);
}

}  // namespace cgmatch
