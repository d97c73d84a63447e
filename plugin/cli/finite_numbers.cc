#include "plugin/cli/finite_numbers.h"

#include <cmath>
#include <cstdlib>
#include <string>

namespace cgmatch {

namespace {

// One value of a float option; lists ("1.4,2") are split by CLI11 before validators run.
std::string FiniteOrError(std::string& value) {
  char* end = nullptr;
  const double number = std::strtod(value.c_str(), &end);
  if (end != value.c_str() && !std::isfinite(number)) return "'" + value + "' is not a finite number";
  return "";  // Anything else is for the option's own conversion to judge.
}

}  // namespace

void RequireFiniteNumbers(CLI::App& app) {
  const CLI::Validator finite(FiniteOrError, "", "FINITE");
  for (CLI::Option* option : app.get_options()) {
    if (option->get_type_name().find("FLOAT") != std::string::npos) option->check(finite);
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) RequireFiniteNumbers(*sub);
}

}  // namespace cgmatch
