#!/usr/bin/env bash
# Configures and builds cgmatch in ${CGMATCH_BUILD_DIR:-build} (${CGMATCH_BUILD_TYPE:-Release};
# only the targets in $CGMATCH_BUILD_TARGETS when set). Extra arguments go to CMake's
# configure step. The compiler's output goes to a log: warnings are shown, and a failed
# configure or build prints its errors and the log's tail and exits 1, so no caller goes on
# with a missing or an older binary.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${CGMATCH_BUILD_DIR:-build}
BUILD_TYPE=${CGMATCH_BUILD_TYPE:-Release}
LOG=${TMPDIR:-/tmp}/cgmatch-build-$(basename "$BUILD_DIR").log
targets=()
for t in ${CGMATCH_BUILD_TARGETS:-}; do targets+=(--target "$t"); done
# ccache shared with install_deps.sh and fresh roots (scripts/fresh_machine_check.sh); paths
# under the checkout are hashed relative to it, so another clone of the same source hits.
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_DIR=${CGMATCH_CCACHE_DIR:-/var/cache/cgmatch/ccache} CCACHE_BASEDIR=$PWD
  # The torch-heavy files use a precompiled header, which ccache caches only when told that
  # the header's macros and __TIME__ do not vary (they do not here).
  export CCACHE_SLOPPINESS=pch_defines,time_macros
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi

step() {
  if ! "$@" >>"$LOG" 2>&1; then
    grep -E "warning|error|Error" "$LOG" | head -100 || true
    tail -30 "$LOG"
    echo "build.sh: failed: $* (full log: $LOG)" >&2
    exit 1
  fi
}
: >"$LOG"
step cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE="$BUILD_TYPE" "${launcher[@]}" "$@"
step cmake --build "$BUILD_DIR" -j"$(nproc)" "${targets[@]}"
grep -E "warning" "$LOG" || true
