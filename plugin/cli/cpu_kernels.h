// Which CPU kernels the running process uses: the BLAS it resolved (the `colmap` package can
// make ATLAS the system libblas.so.3, far slower than OpenBLAS) and OpenBLAS's core type, and
// the instruction set oneDNN (libtorch's convolutions) dispatches to. Speed figures depend on
// these far more than on anything else (docs/speed.md), so `cgmatch bench` and `cgmatch
// version` print them; ONEDNN_MAX_CPU_ISA and OPENBLAS_CORETYPE change them.
#pragma once

#include <string>

namespace cgmatch {

struct BlasInfo {
  std::string library;  // Real path of the loaded BLAS, or "none loaded".
  std::string vendor;   // "OpenBLAS", "ATLAS", "reference", ...
  std::string core;     // OpenBLAS's core type (e.g. "Haswell", "SkylakeX", "Zen"); empty when unknown.
  int num_threads = 0;  // OpenBLAS threads (0 when unknown).
};

BlasInfo DetectBlas();

struct CpuKernels {
  BlasInfo blas;
  std::string onednn_isa;  // oneDNN's effective ISA ("avx2", "avx512_core", ...); empty without oneDNN.
  bool cpu_has_avx512 = false;  // The CPU's AVX-512F, whatever the libraries are capped to.
  std::string convolutions;     // The network's 3x3 convolutions (matcher/winograd_choice.h).
};

CpuKernels DetectCpuKernels();

// One line: "oneDNN avx2, OpenBLAS Haswell, CPU with AVX-512, convolutions Winograd F(2x2,3x3)".
std::string Describe(const CpuKernels& kernels);

}  // namespace cgmatch
