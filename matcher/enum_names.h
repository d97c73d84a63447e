// Enums and their names in one table each: parsing names (train configs, flags, weights
// metadata) and naming values from the same list, so the two cannot drift apart.
#pragma once

#include <initializer_list>
#include <stdexcept>
#include <string>
#include <utility>

namespace cgmatch {

template <typename Enum>
using NameTable = std::initializer_list<std::pair<Enum, const char*>>;

// The value named `name`; std::invalid_argument "unknown WHAT 'NAME' (a, b, c)" otherwise.
template <typename Enum>
Enum EnumFromName(const std::string& name, NameTable<Enum> table, const char* what) {
  std::string known;
  for (const auto& [value, text] : table) {
    if (name == text) return value;
    known += (known.empty() ? "" : ", ") + std::string(text);
  }
  throw std::invalid_argument("unknown " + std::string(what) + " '" + name + "' (" + known + ")");
}

template <typename Enum>
std::string EnumName(Enum value, NameTable<Enum> table) {
  for (const auto& [v, text] : table) {
    if (v == value) return text;
  }
  return "?";
}

}  // namespace cgmatch
