#!/usr/bin/env bash
# scripts/convert_eloftr_ckpt.py on a Lightning-style checkpoint built from the parity
# weights: the converted file must drive cgmatch to exactly the matches of the original.
set -euo pipefail
CGMATCH=$1
PARITY=${CGMATCH_SHARED_PARITY:-$2}
SRC=$3
if [ ! -f "$PARITY/eloftr_full_random_weights.safetensors" ] || ! /usr/bin/python3 -c "import torch" 2>/dev/null; then
  echo "SKIP: parity weights or Debian's python3-torch not available"; exit 0
fi
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 - "$PARITY/eloftr_full_random_weights.safetensors" "$tmp/fake.ckpt" <<'PY'
import json, struct, sys, torch
raw = open(sys.argv[1], "rb").read()
n = struct.unpack("<Q", raw[:8])[0]
header = json.loads(raw[8:8 + n])
types = {"F32": torch.float32, "I64": torch.int64}
sd = {}
for k, v in header.items():
    if k == "__metadata__":
        continue
    b, e = v["data_offsets"]
    t = torch.frombuffer(bytearray(raw[8 + n + b:8 + n + e]), dtype=types[v["dtype"]]).reshape(v["shape"])
    sd["matcher." + k] = t
torch.save({"epoch": 1, "state_dict": sd}, sys.argv[2])
PY
/usr/bin/python3 "$SRC/scripts/convert_eloftr_ckpt.py" "$tmp/fake.ckpt" "$tmp/converted.safetensors"
img=$SRC/../shared/data/train_photos/skimage_photos
for w in "$PARITY/eloftr_full_random_weights.safetensors" "$tmp/converted.safetensors"; do
  "$CGMATCH" match-pair "$img/motorcycle_left.png" "$img/motorcycle_right.png" --config eloftr_full \
    --weights "$w" --match_threshold 0 --output "$tmp/$(basename "$w").txt" 2>/dev/null
done
tail -n +3 "$tmp/eloftr_full_random_weights.safetensors.txt" > "$tmp/a"
tail -n +3 "$tmp/converted.safetensors.txt" > "$tmp/b"
test "$(wc -l < "$tmp/a")" -gt 100
cmp "$tmp/a" "$tmp/b"
echo "converted checkpoint: $(wc -l < "$tmp/a") identical matches"
