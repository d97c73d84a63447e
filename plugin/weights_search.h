// Where the shipped weights are found when no --weights is given: a search path, so that
// an installed cgmatch needs no source tree.
#pragma once

#include <string>
#include <vector>

namespace cgmatch {

// The folders searched, first hit wins: $CGMATCH_WEIGHTS_DIR; then, relative to the binary
// that runs (the cgmatch executable or the Python module), share/cgmatch/weights of its
// prefix — `cmake --install` puts the weights there, and the build tree mirrors that layout
// (build/share/cgmatch/weights links to the source tree's weights/).
std::vector<std::string> WeightsSearchPath();

// The first folder of WeightsSearchPath() holding `file_name`, joined with it; empty when none does.
std::string FindShippedWeights(const std::string& file_name);

}  // namespace cgmatch
