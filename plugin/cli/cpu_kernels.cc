#include "plugin/cli/cpu_kernels.h"

#include "matcher/winograd_choice.h"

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
  using GetCorename = char* (*)();
  if (auto fn = reinterpret_cast<GetCorename>(dlsym(RTLD_DEFAULT, "openblas_get_corename"))) {
    if (const char* core = fn()) blas.core = core;
  }
  return blas;
}

namespace {

// oneDNN 2.x's dnnl_cpu_isa_t values (dnnl_types.h), looked up through the symbol libtorch
// loads, so that no oneDNN header is needed.
std::string OnednnIsaName(int isa) {
  switch (isa) {
    case 0x1: return "sse41";
    case 0x3: return "avx";
    case 0x7: return "avx2";
    case 0x407: return "avx2_vnni";
    case 0xf: return "avx512_mic";
    case 0x1f: return "avx512_mic_4ops";
    case 0x27: return "avx512_core";
    case 0x67: return "avx512_core_vnni";
    case 0xe7: return "avx512_core_bf16";
    case 0x3e7: return "avx512_core_amx";
    default: return "isa " + std::to_string(isa);
  }
}

}  // namespace

CpuKernels DetectCpuKernels() {
  CpuKernels kernels;
  kernels.blas = DetectBlas();
  using GetIsa = int (*)();
  if (auto fn = reinterpret_cast<GetIsa>(dlsym(RTLD_DEFAULT, "dnnl_get_effective_cpu_isa"))) {
    kernels.onednn_isa = OnednnIsaName(fn());
  }
  __builtin_cpu_init();
  kernels.cpu_has_avx512 = __builtin_cpu_supports("avx512f");
  kernels.convolutions = DescribeWinograd();
  return kernels;
}

std::string Describe(const CpuKernels& kernels) {
  std::string text = "oneDNN " + (kernels.onednn_isa.empty() ? std::string("absent") : kernels.onednn_isa);
  text += ", " + (kernels.blas.vendor.empty() ? kernels.blas.library : kernels.blas.vendor);
  if (!kernels.blas.core.empty()) text += " " + kernels.blas.core;
  text += kernels.cpu_has_avx512 ? ", CPU with AVX-512" : ", CPU without AVX-512";
  if (!kernels.convolutions.empty()) text += ", convolutions " + kernels.convolutions;
  return text;
}

}  // namespace cgmatch
