// The line syntax shared by cgmatch's text formats (pairs lists, raw matches, query lists,
// pose files): fields separated by whitespace, as hloc's parsers (`str.split()`) and
// COLMAP's pairs reader read them; a field that begins with '#' starts a comment that runs
// to the end of the line (a '#' line is a comment, as in COLMAP's text files, and
// "a.jpg b.jpg  # note" holds two fields); blank lines carry nothing.
//
// So an image name may not contain whitespace nor begin with '#': such a name cannot be
// written into any of these formats (nor into hloc's or COLMAP's own pairs files) and read
// back. cgmatch refuses such names where images enter a database, and every writer
// checks them, rather than inventing a quoting that no peer would read. A '#' inside a
// name ("img#1.jpg") is an ordinary character.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace cgmatch {

// False when the line holds a NUL byte (binary data, not text); otherwise fills `fields`
// (empty for blank and comment lines).
inline bool SplitFields(const std::string& line, std::vector<std::string>* fields) {
  fields->clear();
  if (line.find('\0') != std::string::npos) return false;
  std::istringstream in(line);
  for (std::string t; in >> t;) {
    if (t[0] == '#') return true;
    fields->push_back(t);
  }
  return true;
}

// Empty when `name` can be a field of these formats, else why not.
inline std::string WhyNameIsNotAField(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name[0] == '#') return "begins with '#' (a comment in pairs files)";
  for (unsigned char c : name) {
    if (c == '\0' || c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f') {
      return "contains whitespace, which separates the fields of pairs files (hloc and COLMAP split on it)";
    }
  }
  return "";
}

// Throws std::invalid_argument naming `file` (the file to be written) and the image.
inline void CheckNameForTextFormats(const std::string& name, const std::string& file) {
  const std::string why = WhyNameIsNotAField(name);
  if (!why.empty()) throw std::invalid_argument(file + ": cannot write image name '" + name + "': it " + why);
}

}  // namespace cgmatch
