#!/usr/bin/env python3
"""Practical peak multiply-add rates of this machine, to set beside `cgmatch bench`'s stage times.

OpenBLAS's sgemm (4096^3) and one oneDNN 3x3 convolution in its blocked layout (256 -> 256
channels at 60x80: a backbone layer of the full model at 640x480), 2 threads. Set
ONEDNN_MAX_CPU_ISA and DNNL_MAX_CPU_ISA to AVX2 or AVX512_CORE to pick oneDNN's kernels.
Usage: /usr/bin/python3 scripts/studies/roofline_probe.py
"""
import time

import torch


def seconds(run, repeats):
    run()  # Warm-up: oneDNN builds its kernel on the first call.
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return sorted(times)


def main():
    torch.set_num_threads(2)
    a, b = torch.randn(4096, 4096), torch.randn(4096, 4096)
    t = seconds(lambda: torch.mm(a, b), 5)
    print(f"sgemm 4096^3: {4096 ** 3 / t[0] / 1e9:.1f} G multiply-adds/s (best of 5)")
    x = torch.randn(1, 256, 60, 80).to_mkldnn()
    w = torch._C._nn.mkldnn_reorder_conv2d_weight(torch.randn(256, 256, 3, 3).to_mkldnn(), [1, 1], [1, 1], [1, 1], 1)
    t = seconds(lambda: torch.mkldnn_convolution(x, w, None, [1, 1], [1, 1], [1, 1], 1), 9)
    macs = 256 * 256 * 9 * 60 * 80
    print(f"oneDNN 3x3 conv 256->256 at 60x80: {macs / t[0] / 1e9:.1f} G/s best, {macs / t[4] / 1e9:.1f} G/s median of 9")


if __name__ == "__main__":
    main()
