#include "plugin/cli/progress_bar.h"

#include <unistd.h>

#include <cstdio>

namespace cgmatch {

ProgressBar::ProgressBar(std::string label, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), start_(std::chrono::steady_clock::now()),
      tty_(isatty(STDERR_FILENO) != 0) {}

ProgressBar::~ProgressBar() { Finish(); }

void ProgressBar::Update(size_t done, size_t total, const std::string& note) {
  const auto now = std::chrono::steady_clock::now();
  // Work resumed from an earlier run does not count towards the rate.
  if (first_done_ == static_cast<size_t>(-1)) first_done_ = done;
  const int decile = total ? static_cast<int>(10 * done / total) : 10;
  const bool due = tty_ ? (now - last_draw_ > std::chrono::milliseconds(100) || done == total)
                        : decile != last_decile_;
  if (!due) return;
  last_draw_ = now;
  last_decile_ = decile;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? static_cast<double>(done - first_done_) / elapsed : 0;
  const double eta = rate > 0 ? static_cast<double>(total - done) / rate : 0;
  constexpr int kWidth = 30;
  const int filled = total ? static_cast<int>(kWidth * done / total) : kWidth;
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(kWidth, '.');
  std::fprintf(stderr, "%s%s [%s] %zu/%zu %s  %.2f %s/s  ETA %d:%02d:%02d%s%s%s", tty_ ? "\r" : "", label_.c_str(),
               bar.c_str(), done, total, unit_.c_str(), rate, unit_.c_str(), static_cast<int>(eta) / 3600,
               static_cast<int>(eta) / 60 % 60, static_cast<int>(eta) % 60, note.empty() ? "" : "  ", note.c_str(),
               tty_ ? "  " : "\n");
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressBar::Finish() {
  if (finished_) return;
  finished_ = true;
  if (drawn_ && tty_) std::fprintf(stderr, "\n");
}

}  // namespace cgmatch
