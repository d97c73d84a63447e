#include "matcher/config_resolution.h"

#include <algorithm>
#include <cstdlib>
#include <optional>
#include <stdexcept>

#include "matcher/image_rotation.h"

namespace cgmatch {

void CheckScaleSearch(const std::vector<double>& factors) {
  for (double f : factors) {
    if (!(f >= 1 && f <= 8)) throw std::invalid_argument("scale_search factors must be in [1, 8], not " + std::to_string(f));
  }
}

std::vector<double> ScaleSearchFromString(const std::string& text) {
  std::vector<double> factors;
  size_t begin = 0;
  while (begin <= text.size()) {
    const size_t comma = std::min(text.find(',', begin), text.size());
    const std::string item = text.substr(begin, comma - begin);
    char* end = nullptr;
    const double f = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0') throw std::invalid_argument("'" + text + "' is not a list of numbers");
    factors.push_back(f);
    begin = comma + 1;
  }
  CheckScaleSearch(factors);
  return factors;
}

RotationChoice RotationChoiceFromString(const std::string& name) {
  if (name == "matches") return RotationChoice::kMostMatches;
  if (name == "covisibility") return RotationChoice::kCovisibility;
  throw std::invalid_argument("unknown rotation choice '" + name + "' (matches, covisibility)");
}

std::string RotationChoiceName(RotationChoice choice) {
  return choice == RotationChoice::kCovisibility ? "covisibility" : "matches";
}

void MatcherOptions::Check() const {
  if (!config.empty()) MatcherConfigByName(config);
  if (resize_max < 0 || (resize_max > 0 && resize_max < 32)) throw std::invalid_argument("resize_max must be 0 or >= 32");
  if (rotations.empty()) throw std::invalid_argument("rotations must name at least one angle");
  for (int degrees : rotations) QuarterTurnsOf(degrees);
  if (!(min_fine_confidence >= 0 && min_fine_confidence < 1)) throw std::invalid_argument("min_fine_confidence must be in [0, 1)");
  if (scale_search) CheckScaleSearch(*scale_search);
}

ResolvedMatcherConfig ResolveMatcherConfig(const MatcherOptions& options,
                                           const std::map<std::string, std::string>& metadata) {
  std::string config_name = options.config;
  // Files written by cgmatch name their config; other files may use the key otherwise (the
  // parity tensors say "full"), so only a known config name counts.
  const auto trained_for = metadata.find("config");
  const auto names = MatcherConfigNames();
  if (trained_for != metadata.end() && std::find(names.begin(), names.end(), trained_for->second) != names.end()) {
    if (config_name.empty()) config_name = trained_for->second;
    if (config_name != trained_for->second) {
      throw std::invalid_argument(options.weights + ": trained for config '" + trained_for->second + "', not '" +
                                  config_name + "' (leave --config out to use the weights' own)");
    }
  }
  ResolvedMatcherConfig r;
  r.config = MatcherConfigByName(config_name.empty() ? "cgmatch_tiny" : config_name);
  if (options.threshold >= 0) r.config.coarse_matching.threshold = options.threshold;
  if (options.max_matches >= 0) r.config.coarse_matching.max_matches = options.max_matches;
  // Files without a key use ELoFTR's choice.
  const auto value = [&](const char* key, auto parse) -> std::optional<decltype(parse(std::string()))> {
    const auto it = metadata.find(key);
    if (it == metadata.end()) return std::nullopt;
    try {
      return parse(it->second);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(options.weights + ": metadata " + key + ": " + e.what());
    }
  };
  ConfidenceConfig& confidence = r.config.confidence;
  confidence.mode = value("attention", AttentionModeFromString).value_or(confidence.mode);
  confidence.variant = value("confidence_variant", ConfidenceVariantFromString).value_or(confidence.variant);
  if (const auto window = value("subpixel_window", SubpixelWindowFromString)) {
    r.config.fine.centred_subpixel_window = *window == SubpixelWindow::kCentred;
  }
  const std::optional<SubpixelFit> fit = options.subpixel ? options.subpixel : value("subpixel", SubpixelFitFromString);
  if (fit) r.config.fine.quadratic_subpixel = *fit == SubpixelFit::kQuadratic;
  const std::optional<Refinement> refinement =
      options.refinement ? options.refinement : value("refinement", RefinementFromString);
  r.patch_refinement = refinement == Refinement::kPatch;
  const std::vector<double> factors =
      options.scale_search ? *options.scale_search
                           : value("scale_search", ScaleSearchFromString).value_or(std::vector<double>{});
  for (double f : factors) {
    if (f > 1 && std::find(r.downscales.begin(), r.downscales.end(), f) == r.downscales.end()) {
      r.downscales.push_back(f);
    }
  }
  const auto temperature = metadata.find("subpixel_temperature");
  if (temperature != metadata.end()) {
    char* end = nullptr;
    const double t = std::strtod(temperature->second.c_str(), &end);
    if (end == temperature->second.c_str() || *end != '\0' || !(t > 0)) {
      throw std::invalid_argument(options.weights + ": metadata subpixel_temperature '" + temperature->second +
                                  "' is not a positive number");
    }
    r.config.fine.local_regress_temperature = t;
  }
  return r;
}

}  // namespace cgmatch
