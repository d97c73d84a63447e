// A PNG of a pair's matches (lines coloured by confidence) above the two confidence maps
// W1, W2 drawn as heatmaps.
#pragma once

#include <string>

#include "matcher/matcher.h"

namespace cgmatch {

void WriteMatchVisualization(const std::string& path, const GrayImage& image0, const GrayImage& image1,
                             const MatchResult& result);

}  // namespace cgmatch
