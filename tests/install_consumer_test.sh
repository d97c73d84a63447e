#!/usr/bin/env bash
# `cmake --install` of the build tree into a temporary prefix, then a program outside the
# tree (tests/consumer) built with find_package(cgmatch) against it and run; and the
# installed CLI and Python module find the installed weights.
set -euo pipefail
BUILD=$1
SOURCE=$2
PREFIX=$(mktemp -d)
trap 'rm -rf "$PREFIX"' EXIT
cmake --install "$BUILD" --prefix "$PREFIX/install" >/dev/null
cmake -S "$SOURCE/tests/consumer" -B "$PREFIX/consumer" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$PREFIX/install" >/dev/null
cmake --build "$PREFIX/consumer" -j2 >/dev/null
mkdir -p "$PREFIX/out"
"$PREFIX/consumer/consumer" "$PREFIX/out"
# The installed CLI and Python module take their default weights from <prefix>/share/cgmatch/weights.
WEIGHTS="$PREFIX/install/share/cgmatch/weights/cgmatch_tiny.safetensors"
/usr/bin/python3 -c "
import numpy as np, sys
x, y = np.meshgrid(np.arange(320), np.arange(240))
for name, s in (('a', 0), ('b', 6.5)):
    v = 127 + 60 * np.sin((x + s) * 0.21) * np.cos(y * 0.17) + 50 * np.sin((x + s + 2 * y) * 0.05)
    open(sys.argv[1] + '/' + name + '.pgm', 'wb').write(b'P5\n320 240\n255\n' + np.round(v).astype(np.uint8).tobytes())
" "$PREFIX/out"
"$PREFIX/install/bin/cgmatch" match-pair "$PREFIX/out/a.pgm" "$PREFIX/out/b.pgm" --output "$PREFIX/out/m.txt" \
  | tee "$PREFIX/out/cli.log"
grep -qF "($WEIGHTS," "$PREFIX/out/cli.log"
python_dir=$(ls -d "$PREFIX"/install/lib/python3*/dist-packages)
(cd "$PREFIX" && PYTHONPATH="$python_dir" /usr/bin/python3 -c "
import cgmatch, cgmatch_hloc
d = cgmatch.Matcher().describe()
assert '($WEIGHTS,' in d, d
print('installed module:', cgmatch.__file__, d)")
echo "install consumer: ok"
