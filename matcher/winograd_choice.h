// Which Winograd convolutions the network runs on the CPU (torch-free, for the CLI's reports).
#pragma once

#include <string>

namespace cgmatch {

// Which Winograd the network's stride-1 3x3 convs run on the CPU, from CGMATCH_WINOGRAD (read
// when a model is fused):
// - unset or "f2x3": WinogradF2x3 on every x86-64 CPU (2.25x fewer multiply-adds; its kernels
//   take 1.8x the dense weights' memory);
// - "onednn": oneDNN's F(4x4, 3x3) through OnednnConv3x3 where oneDNN has it (avx512_core; an
//   ONEDNN_MAX_CPU_ISA cap below it counts), WinogradF2x3 elsewhere: 4x fewer multiply-adds,
//   3.8x the weights' memory and a larger scratchpad;
// - "0": none, libtorch's direct convolutions.
// Anything else throws std::invalid_argument.
enum class WinogradChoice { kNone, kF2x3, kOnednn };
WinogradChoice ChosenWinograd();
// ChosenWinograd() is kOnednn and oneDNN has the kernels for this CPU.
bool OnednnWinogradAvailable();
// One phrase for reports: "Winograd F(2x2,3x3)", "oneDNN Winograd F(4x4,3x3)" or "direct".
std::string DescribeWinograd();

}  // namespace cgmatch
