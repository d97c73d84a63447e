#!/usr/bin/env python3
"""Convert an official EfficientLoFTR Lightning checkpoint into cgmatch safetensors.

The official checkpoint (e.g. weights/eloftr_outdoor.ckpt) is a pickle whose
ckpt['state_dict'] holds the training-form weights with keys prefixed 'matcher.'.
cgmatch uses the official names without that prefix, so the conversion only strips it
and writes the tensors (F32/F16/BF16/I64) in the safetensors layout. Runs with Debian's
python3-torch; no safetensors package is needed.

    python3 scripts/convert_eloftr_ckpt.py eloftr_outdoor.ckpt eloftr_outdoor.safetensors
"""
import argparse
import json
import struct
import sys

import torch

DTYPES = {torch.float32: "F32", torch.float16: "F16", torch.bfloat16: "BF16", torch.int64: "I64"}


def convert(state_dict):
    tensors = {}
    for key, value in state_dict.items():
        if not key.startswith("matcher."):
            continue  # Lightning also stores loss/metric state; the model is under 'matcher.'.
        if value.dtype not in DTYPES:
            sys.exit(f"tensor {key} has unsupported dtype {value.dtype}")
        tensors[key[len("matcher."):]] = value.detach().cpu().contiguous()
    if not tensors:
        sys.exit("no 'matcher.' keys: not an EfficientLoFTR Lightning checkpoint")
    return tensors


def write_safetensors(path, tensors, metadata):
    header = {"__metadata__": metadata}
    offset = 0
    blobs = []
    for name in sorted(tensors):
        t = tensors[name]
        data = t.view(torch.uint8).numpy().tobytes() if t.dim() > 0 else t.reshape(1).view(torch.uint8).numpy().tobytes()
        header[name] = {"dtype": DTYPES[t.dtype], "shape": list(t.shape), "data_offsets": [offset, offset + len(data)]}
        offset += len(data)
        blobs.append(data)
    text = json.dumps(header).encode()
    text += b" " * ((8 - (8 + len(text)) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(text)))
        f.write(text)
        for blob in blobs:
            f.write(blob)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint")
    parser.add_argument("output")
    args = parser.parse_args()
    ckpt = torch.load(args.checkpoint, map_location="cpu")
    state_dict = ckpt.get("state_dict", ckpt) if isinstance(ckpt, dict) else None
    if not isinstance(state_dict, dict):
        sys.exit(f"{args.checkpoint}: no state_dict")
    tensors = convert(state_dict)
    write_safetensors(args.output, tensors, {"format": "cgmatch", "source": args.checkpoint})
    print(f"{args.output}: {len(tensors)} tensors")


if __name__ == "__main__":
    main()
