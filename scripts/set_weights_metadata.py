#!/usr/bin/env python3
"""Set keys of a safetensors file's __metadata__ (how `cgmatch` runs the weights), leaving
the tensors byte for byte as they are.

usage: set_weights_metadata.py IN.safetensors OUT.safetensors KEY=VALUE [KEY=VALUE ...]

Keys cgmatch reads: config, attention, subpixel_window (eloftr|centred), subpixel_temperature,
subpixel (expectation|quadratic). IN and OUT may be the same file. Standard library only.
"""
import json
import os
import struct
import sys


def main(argv):
    if len(argv) < 4 or any("=" not in a for a in argv[3:]):
        sys.exit(__doc__)
    src, dst = argv[1], argv[2]
    with open(src, "rb") as f:
        data = f.read()
    if len(data) < 8:
        sys.exit(f"{src}: too short for a safetensors file")
    (n,) = struct.unpack("<Q", data[:8])
    if 8 + n > len(data):
        sys.exit(f"{src}: header length {n} runs past the end of the file")
    header = json.loads(data[8:8 + n])
    metadata = header.setdefault("__metadata__", {})
    for item in argv[3:]:
        key, value = item.split("=", 1)
        metadata[key] = value
    encoded = json.dumps(header, separators=(",", ":")).encode()
    encoded += b" " * (-len(encoded) % 8)  # Keep the tensor data 8-byte aligned.
    tmp = dst + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(encoded)) + encoded + data[8 + n:])
    os.replace(tmp, dst)
    print(f"{dst}: metadata {json.dumps(metadata, sort_keys=True)}")


if __name__ == "__main__":
    main(sys.argv)
