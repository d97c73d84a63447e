// `cgmatch match-pair` as a library call: the network on two image files, the raw matches
// written to a raw-matches text file (docs/formats.md) and, when asked, both confidence maps
// and the pair's co-visibility score to an HDF5 file. The images and the result come back, so
// that a caller can draw them (the CLI's --visualize).
#pragma once

#include <string>

#include "matcher/matcher.h"
#include "plugin/step.h"

namespace cgmatch {

struct MatchPairOptions {
  std::string image0, image1;     // Image files; the raw-matches file names the pair by these paths.
  std::string output;             // Raw-matches text; "-": standard output.
  std::string confidence_output;  // HDF5 with both maps and the score (ConfidenceMapsFile); empty: none.
  bool confidence_maps = false;   // Keep the maps in `result` (for drawing them).
  MatcherOptions matcher;         // No weights: the shipped ones.
};

struct MatchPairResult {
  std::string matcher;  // Matcher::Describe().
  GrayImage image0, image1;
  MatchResult matches;  // COLMAP pixel coordinates.
};

MatchPairResult MatchImagePair(const MatchPairOptions& options, const StepCallbacks& callbacks = {});

}  // namespace cgmatch
