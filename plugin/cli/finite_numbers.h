// Every floating-point flag of every command refuses NaN and infinities: "nan" parses as a
// double, and every comparison with it is false, so a threshold of NaN would silently keep
// (or drop) everything. One validator, attached to every option whose value type is a float.
#pragma once

#include <CLI/CLI.hpp>

namespace cgmatch {

// Call after every command is registered and before parsing.
void RequireFiniteNumbers(CLI::App& app);

}  // namespace cgmatch
