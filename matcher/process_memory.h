// The process's peak resident set size, for the per-stage memory figures of `cgmatch bench`.
#pragma once

#include <sys/resource.h>

namespace cgmatch {

// Highest resident set size of this process so far, in MiB (Linux reports KiB).
inline double PeakRssMegabytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

}  // namespace cgmatch
