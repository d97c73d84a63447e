// From the options and a weights file's metadata to the network's configuration, torch-free:
// which config the weights were trained for, and what their training chose (the attention and
// confidence variant, the stage-2 window, the sub-pixel fit and temperature, the refinement
// and the scale search to ship), with the options overriding the fit, the refinement, the
// scale search, the threshold and the match cap. Matcher's constructor runs it before building
// the network; a caller can run it without one.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "matcher/config.h"
#include "matcher/matcher_options.h"

namespace cgmatch {

// The scale search's factors: each in [1, 8], else std::invalid_argument; from "1.4,2" (the
// metadata's form, as the CLI's flag).
void CheckScaleSearch(const std::vector<double>& factors);
std::vector<double> ScaleSearchFromString(const std::string& text);

struct ResolvedMatcherConfig {
  MatcherConfig config;
  bool patch_refinement = false;
  std::vector<double> downscales;  // The scale search's factors, deduplicated, without 1.
};

// `metadata`: the weights' safetensors metadata (empty without weights). Throws
// std::invalid_argument naming options.weights and the key for a value it cannot parse, and
// when options.config contradicts the config the weights were trained for.
ResolvedMatcherConfig ResolveMatcherConfig(const MatcherOptions& options,
                                           const std::map<std::string, std::string>& metadata);

}  // namespace cgmatch
