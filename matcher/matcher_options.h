// What a caller chooses of the network (MatcherOptions), torch-free: matcher.h's Matcher
// takes it, and ResolveMatcherConfig (config_resolution.h) turns it and a weights file's
// metadata into the network's configuration.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "matcher/config.h"

namespace cgmatch {

// How a pair searched at several rotations picks its turn (MatcherOptions::rotation_choice).
enum class RotationChoice {
  kMostMatches,   // Every turn matched; the one with the most matches wins.
  kCovisibility,  // Every turn scored from the confidence maps (Matcher::Covisibility); only
                  // the best scored turn is matched.
};
RotationChoice RotationChoiceFromString(const std::string& name);  // "matches", "covisibility".
std::string RotationChoiceName(RotationChoice choice);             // RotationChoiceFromString's spelling.

struct MatcherOptions {
  // See MatcherConfigNames(). Empty: the config named in the weights' metadata (weights
  // trained by cgmatch record it), else cgmatch_tiny.
  std::string config;
  std::string weights;                  // safetensors file; empty: random initialisation.
  int resize_max = 1024;                // Longest side fed to the network (hloc's default); 0: no limit.
  double threshold = -1;                // Coarse threshold; < 0: the config's.
  int max_matches = -1;                 // Cap on coarse matches; < 0: the config's.
  bool confidence_maps = false;         // Also return W1, W2 when the attention does not use them.
  // Rotations of the second image tried for every pair (clockwise degrees, multiples of 90);
  // the one with the most matches wins. The network is not rotation invariant, so
  // collections with upside-down or sideways views need {0, 180} or {0, 90, 180, 270}; each
  // extra angle costs one more backbone pass per image and one more match per pair.
  std::vector<int> rotations = {0};
  // With several rotations: kCovisibility matches a pair once, at the turn its co-visibility
  // score prefers, instead of once per turn (a score costs about a seventh of a match: 116
  // against ~800 ms on the temple ring, docs/covisibility.md). A pair that no turn makes
  // co-visible is matched at its best scored turn all the same.
  RotationChoice rotation_choice = RotationChoice::kMostMatches;
  // Scale changes searched: for each factor f > 1 the pair is also matched with the first
  // image, then with the second, fed to the network at 1/f of its size, and the candidate
  // with the most matches wins (the pair as given on a tie). The coarse grid matches one cell
  // to one cell, so past a scale change of about 1.5 the network's matches lose precision and
  // then fall apart; at a downscale of f the change it sees shrinks by f. The search runs only
  // for pairs whose matches as given look off scale (LooksOffScale, matcher/local_scale.h:
  // few, disagreeing, or zoomed past 1.25x), unless scale_search_every_pair; for those, each
  // factor costs two more coarse matches at 1/f^2 of one image's pixels, and an image in its
  // first searched pair one more backbone pass at 1/f^2 of its pixels (its ImageFeatures keep
  // it). Empty (or only 1s): off. Unset: the weights' metadata "scale_search" ("1.4,2"), else off.
  std::optional<std::vector<double>> scale_search;
  bool scale_search_every_pair = false;
  // Sub-pixel offsets: ELoFTR's stage-2 expectation or a parabola through the stage-1
  // similarity (FineConfig::quadratic_subpixel). Unset: the weights' metadata "subpixel", else
  // the expectation.
  std::optional<SubpixelFit> subpixel;
  // Drops matches whose stage-1 peak (FineMatches::fine_confidence, in [0, 1]) is below this:
  // an ambiguous peak is often the wrong pixel. 0 keeps every match, as ELoFTR does.
  double min_fine_confidence = 0;
  // After the network: kPatch moves each second-image point by Lucas–Kanade on the intensities
  // of the network input (RefineMatchesOnPatches, matcher/patch_refinement.h), kNone keeps the
  // network's points. Unset: the weights' metadata "refinement", else none.
  std::optional<Refinement> refinement;
  void Check() const;
};

}  // namespace cgmatch
