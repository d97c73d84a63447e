#include <util/version.h>

#include <cstdio>
#include <thread>

#include "plugin/cli/cpu_kernels.h"
#include "plugin/cli/commands.h"

namespace cgmatch {

void RegisterVersionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("version", "Print versions, the BLAS in use and thread counts");
  cmd->callback([] {
    const CpuKernels kernels = DetectCpuKernels();
    const BlasInfo& blas = kernels.blas;
    std::printf("cgmatch %s\n", CGMATCH_VERSION);
    std::printf("COLMAP library %s (linked)\n", colmap::COLMAP_VERSION.c_str());
    std::printf("BLAS: %s (%s), threads %d\n", blas.vendor.empty() ? "-" : blas.vendor.c_str(),
                blas.library.c_str(), blas.num_threads);
    std::printf("kernels: %s\n", Describe(kernels).c_str());
    std::printf("hardware threads: %u\n", std::thread::hardware_concurrency());
  });
}

}  // namespace cgmatch
