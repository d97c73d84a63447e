// Which BLAS the running process resolved (the `colmap` package can make ATLAS the
// system libblas.so.3, which is far slower than OpenBLAS).
#pragma once

#include <string>

namespace cgmatch {

struct BlasInfo {
  std::string library;  // Real path of the loaded BLAS, or "none loaded".
  std::string vendor;   // "OpenBLAS", "ATLAS", "reference", ...
  int num_threads = 0;  // OpenBLAS threads (0 when unknown).
};

BlasInfo DetectBlas();

}  // namespace cgmatch
