// Where a command prints its summary line: standard output, unless the command's output file
// is "-" (standard output itself), where the summary goes to standard error so that the
// output stays what its format says.
#pragma once

#include <cstdio>
#include <string>

namespace cgmatch {

inline std::FILE* SummaryStream(const std::string& output_path) { return output_path == "-" ? stderr : stdout; }

}  // namespace cgmatch
