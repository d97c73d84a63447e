#include "plugin/blas_info.h"

#include <dlfcn.h>
#include <link.h>

#include <filesystem>
#include <vector>

namespace cgmatch {

BlasInfo DetectBlas() {
  std::vector<std::string> loaded;
  dl_iterate_phdr(
      [](dl_phdr_info* info, size_t, void* data) {
        if (info->dlpi_name && *info->dlpi_name) static_cast<std::vector<std::string>*>(data)->push_back(info->dlpi_name);
        return 0;
      },
      &loaded);
  BlasInfo blas;
  blas.library = "none loaded";
  for (const auto& name : loaded) {
    const std::string real = std::filesystem::weakly_canonical(name).string();
    if (name.find("libblas") == std::string::npos && real.find("openblas") == std::string::npos &&
        real.find("atlas") == std::string::npos) {
      continue;
    }
    blas.library = real;
    blas.vendor = real.find("openblas") != std::string::npos ? "OpenBLAS"
                  : real.find("atlas") != std::string::npos  ? "ATLAS"
                                                             : "reference";
    break;
  }
  using GetThreads = int (*)();
  if (auto fn = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"))) {
    blas.num_threads = fn();
  }
  return blas;
}

}  // namespace cgmatch
