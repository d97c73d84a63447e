// A progress bar with rate and ETA for every long loop of the command line. On a
// terminal it redraws one line; in logs (CI) it prints a line every 10 %.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace cgmatch {

class ProgressBar {
 public:
  ProgressBar(std::string label, std::string unit);
  ~ProgressBar();
  // `note` is shown after the ETA (e.g. the current loss).
  void Update(size_t done, size_t total, const std::string& note = "");
  void Finish();

 private:
  std::string label_;
  std::string unit_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  size_t first_done_ = static_cast<size_t>(-1);
  int last_decile_ = -1;
  bool tty_;
  bool drawn_ = false;
  bool finished_ = false;
};

}  // namespace cgmatch
