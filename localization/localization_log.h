// The per-query log of `cgmatch localize`: one CSV row per query, appended and flushed as
// each query finishes. It carries the pose as well, so an interrupted run resumes from it
// (a row cut short by a kill is ignored and that query is localized again).
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "localization/query_localizer.h"

namespace cgmatch {

class LocalizationLog {
 public:
  // Creates the file with its header, or appends to an existing log (resume).
  LocalizationLog(const std::string& path, bool append);
  void Append(const QueryResult& result);

  // The complete rows of a log; throws naming the file when its header is not ours.
  static std::vector<QueryResult> Read(const std::string& path);

 private:
  std::string path_;
  std::ofstream file_;
};

}  // namespace cgmatch
