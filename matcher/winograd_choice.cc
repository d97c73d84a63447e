#include "matcher/winograd_choice.h"

#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include <oneapi/dnnl/dnnl.hpp>

namespace cgmatch {

WinogradChoice ChosenWinograd() {
  const char* v = std::getenv("CGMATCH_WINOGRAD");
  if (v == nullptr || std::strcmp(v, "f2x3") == 0 || *v == '\0') return WinogradChoice::kF2x3;
  if (std::strcmp(v, "onednn") == 0) return WinogradChoice::kOnednn;
  if (std::strcmp(v, "0") == 0) return WinogradChoice::kNone;
  throw std::invalid_argument(std::string("CGMATCH_WINOGRAD: expected f2x3, onednn or 0, not '") + v + "'");
}

bool OnednnWinogradAvailable() {
  return ChosenWinograd() == WinogradChoice::kOnednn && dnnl::get_effective_cpu_isa() >= dnnl::cpu_isa::avx512_core;
}

std::string DescribeWinograd() {
  switch (ChosenWinograd()) {
    case WinogradChoice::kNone: return "direct";
    case WinogradChoice::kOnednn:
      if (OnednnWinogradAvailable()) return "oneDNN Winograd F(4x4,3x3)";
      break;
    case WinogradChoice::kF2x3: break;
  }
  return "Winograd F(2x2,3x3)";
}

}  // namespace cgmatch
