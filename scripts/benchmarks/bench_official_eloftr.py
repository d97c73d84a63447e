#!/usr/bin/env python3
"""Times the official ELoFTR (zju3dv/EfficientLoFTR) on CPU, per stage, for the side-by-side
benchmark in README "Speed". Needs only Debian's python3-torch: the official code's imports
that Debian does not package (einops, yacs, kornia, loguru, pytorch_lightning, joblib) are
replaced by the few functions the inference path uses, written below.

usage: bench_official_eloftr.py OFFICIAL_SRC_PARENT WEIGHTS.safetensors REFERENCE.safetensors
                                [--sizes 640x480,832x832] [--threads 2] [--repeats 3]
OFFICIAL_SRC_PARENT holds the official `src/` folder; the weights are the official
state_dict in training form (shared/parity); the reference file supplies the 640x480 images.
"""
import argparse, json, os, re, resource, statistics, sys, tempfile, time, types

import numpy as np
import torch
import torch.nn.functional as F

SHIMS = {
"einops/__init__.py": "from .einops import rearrange, repeat\n",
"einops/einops.py": r'''
import re, torch
def _parse(side):
    return [g.split() if g else [t] for g, t in re.findall(r"\(([^)]*)\)|(\S+)", side)]
def rearrange(x, pattern, **sizes):
    lhs, rhs = [_parse(s) for s in pattern.split("->")]
    known = dict(sizes)
    for group, dim in zip(lhs, x.shape):
        unknown = [a for a in group if a not in known]
        prod = 1
        for a in group:
            if a in known: prod *= known[a]
        if unknown: known[unknown[0]] = dim // prod
    flat = [a for g in lhs for a in g]
    x = x.reshape([known[a] for a in flat])
    order = [a for g in rhs for a in g]
    x = x.permute([flat.index(a) for a in order])
    out = []
    for g in rhs:
        n = 1
        for a in g: n *= known[a]
        out.append(n)
    return x.reshape(out)
def repeat(x, pattern, **sizes):
    raise NotImplementedError("einops.repeat is not on the inference path")
''',
"yacs/__init__.py": "",
"yacs/config.py": "class CfgNode(dict):\n    def __getattr__(self, k):\n        return self[k]\n    def __setattr__(self, k, v):\n        self[k] = v\n",
"loguru/__init__.py": "class _Logger:\n    def __getattr__(self, name):\n        return lambda *a, **k: None\nlogger = _Logger()\n",
"joblib/__init__.py": "",
"pytorch_lightning/__init__.py": "",
"pytorch_lightning/utilities/__init__.py": "def rank_zero_only(f):\n    return f\n",
"kornia/__init__.py": "",
"kornia/utils/__init__.py": "from .grid import create_meshgrid\n",
"kornia/utils/grid.py": r'''
import torch
def create_meshgrid(height, width, normalized_coordinates=True, device=None, dtype=torch.float32):
    xs = torch.linspace(0, width - 1, width, device=device, dtype=dtype)
    ys = torch.linspace(0, height - 1, height, device=device, dtype=dtype)
    if normalized_coordinates:
        xs = (xs / (width - 1) - 0.5) * 2
        ys = (ys / (height - 1) - 0.5) * 2
    gx, gy = torch.meshgrid(xs, ys, indexing="xy")
    return torch.stack([gx, gy], -1)[None]
''',
"kornia/geometry/__init__.py": "",
"kornia/geometry/subpix/__init__.py": "from . import dsnt\n",
"kornia/geometry/subpix/dsnt.py": r'''
import torch
from kornia.utils.grid import create_meshgrid
def spatial_expectation2d(input, normalized_coordinates=True):
    b, n, h, w = input.shape
    grid = create_meshgrid(h, w, normalized_coordinates, input.device, input.dtype).reshape(-1, 2)
    return (input.reshape(b, n, -1, 1) * grid).sum(2)
''',
}


def read_safetensors(path):
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
        data = f.read()
    dtypes = {"F32": np.float32, "F16": np.float16, "I64": np.int64}
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        a, b = info["data_offsets"]
        out[name] = torch.from_numpy(np.frombuffer(data[a:b], dtype=dtypes[info["dtype"]]).reshape(info["shape"]).copy())
    return out


# oneDNN 2.x's dnnl_cpu_isa_t values, as plugin/cpu_kernels.cc names them.
ONEDNN_ISAS = {0x1: "sse41", 0x3: "avx", 0x7: "avx2", 0x407: "avx2_vnni", 0xf: "avx512_mic",
               0x1f: "avx512_mic_4ops", 0x27: "avx512_core", 0x67: "avx512_core_vnni",
               0xe7: "avx512_core_bf16", 0x3e7: "avx512_core_amx"}


def kernels():
    """The kernels this process's torch uses, in `cgmatch bench`'s words."""
    import ctypes
    try:
        isa = ctypes.CDLL("libdnnl.so.2").dnnl_get_effective_cpu_isa()
        text = "oneDNN " + ONEDNN_ISAS.get(isa, f"isa {isa}")
    except OSError:
        text = "oneDNN absent"
    try:
        core = ctypes.CDLL("libblas.so.3").openblas_get_corename
        core.restype = ctypes.c_char_p
        text += ", OpenBLAS " + core().decode()
    except (OSError, AttributeError):
        text += ", BLAS without OpenBLAS's core name"
    with open("/proc/cpuinfo") as f:
        text += ", CPU with AVX-512" if " avx512f" in f.read() else ", CPU without AVX-512"
    return text


def main():
    p = argparse.ArgumentParser()
    p.add_argument("official")
    p.add_argument("weights")
    p.add_argument("reference")
    p.add_argument("--sizes", default="640x480,832x832")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threshold", type=float, default=0.0)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    print(f"official kernels: {kernels()}")
    shim_dir = tempfile.mkdtemp(prefix="eloftr_shims_")
    for rel, text in SHIMS.items():
        os.makedirs(os.path.dirname(os.path.join(shim_dir, rel)), exist_ok=True)
        with open(os.path.join(shim_dir, rel), "w") as f:
            f.write(text)
    sys.path[:0] = [shim_dir, args.official]
    from src.loftr import LoFTR, full_default_cfg, reparameter
    import copy

    ref = read_safetensors(args.reference)
    base0, base1 = ref["image0"], ref["image1"]
    for size in args.sizes.split(","):
        w, h = map(int, size.split("x"))
        cfg = copy.deepcopy(full_default_cfg)
        cfg["match_coarse"]["thr"] = args.threshold
        model = LoFTR(config=cfg)
        model.load_state_dict(read_safetensors(args.weights))
        model = reparameter(model).eval()
        times = {}
        def timed(name, module):
            forward = module.forward
            def wrapper(*a, **k):
                t = time.perf_counter()
                r = forward(*a, **k)
                times.setdefault(name, []).append(1000 * (time.perf_counter() - t))
                return r
            module.forward = wrapper
        for name in ["backbone", "loftr_coarse", "coarse_matching", "fine_preprocess", "fine_matching"]:
            timed(name, getattr(model, name))
        resize = lambda im: F.interpolate(im[None, None], size=(h, w), mode="bilinear", align_corners=False)
        batch = {"image0": resize(base0), "image1": resize(base1)}
        totals, matches = [], 0
        with torch.no_grad():
            for r in range(args.repeats + 1):  # The first run warms up and is not counted.
                data = dict(batch)
                t = time.perf_counter()
                model(data)
                if r > 0:
                    totals.append(1000 * (time.perf_counter() - t))
                matches = int(data["mkpts0_f"].shape[0])
        med = {k: statistics.median(v[1:]) for k, v in times.items()}
        print(f"official {w}x{h} threads={args.threads}: backbone {med['backbone']:.0f} transformer "
              f"{med['loftr_coarse']:.0f} coarse {med['coarse_matching']:.0f} fpn {med['fine_preprocess']:.0f} "
              f"fine {med['fine_matching']:.0f} total {statistics.median(totals):.0f} ms, {matches} matches, "
              f"peak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
