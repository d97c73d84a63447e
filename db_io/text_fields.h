// The line syntax shared by cgmatch's text formats (pairs lists, raw matches): fields
// separated by whitespace, '#' starts a comment, blank lines carry nothing.
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace cgmatch {

// False when the line holds a NUL byte (binary data, not text); otherwise fills `fields`
// (empty for blank and comment-only lines).
inline bool SplitFields(std::string line, std::vector<std::string>* fields) {
  fields->clear();
  if (line.find('\0') != std::string::npos) return false;
  const auto hash = line.find('#');
  if (hash != std::string::npos) line.resize(hash);
  std::istringstream in(line);
  for (std::string t; in >> t;) fields->push_back(t);
  return true;
}

}  // namespace cgmatch
