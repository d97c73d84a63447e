#!/usr/bin/env bash
# The test command of README (and of .ci/run): installs what is missing, builds, runs the
# whole suite (unit + integration through the real colmap binary), then the unit tests
# again under AddressSanitizer + UndefinedBehaviorSanitizer. Prints the time of each phase.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
phase() { echo "== [$(( $(date +%s) - start )) s] $*"; }

phase "dependencies (scripts/install_deps.sh)"
bash scripts/install_deps.sh

# COLMAP 4.2.1 (Debian sid's, in a root of its own) for the Colmap4Interop tests. Under CI a
# failed install fails the run; elsewhere (no network, say) those tests skip with one line.
phase "COLMAP 4 root (scripts/install_colmap4.sh)"
if ! bash scripts/install_colmap4.sh; then
  if [ "${CI:-}" = true ]; then
    echo "== CI needs the COLMAP 4 root (the line above says why it could not be made)" >&2
    exit 1
  fi
  echo "== the COLMAP 4 interop tests will be skipped (the line above says why)"
fi

phase "build (Release)"
# A failed build fails the run (build.sh exits 1 and shows the error): an older binary left
# in build/ is never tested.
bash scripts/build.sh
test -x build/plugin/cgmatch

phase "tests (ctest: unit + integration)"
(cd build && ctest -j"$(nproc)" --output-on-failure --timeout 600)

# The sanitizer settings hold for the build too: gtest_discover_tests runs each test binary
# (--gtest_list_tests) as a build step, and LeakSanitizer checks that run as well.
# LeakSanitizer is left on; COLMAP's and glog's static singletons are not leaks we own,
# so leaks are reported for our own test binaries only through the suppressions file.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export LSAN_OPTIONS=suppressions=$PWD/scripts/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

phase "sanitizer build (ASan + UBSan, torch-free unit test targets)"
CGMATCH_BUILD_DIR=build-asan CGMATCH_BUILD_TYPE=Debug CGMATCH_BUILD_TARGETS="db_io_tests localization_tests \
  safetensors_tests image_rotation_tests patch_refinement_tests covisibility_tests local_scale_tests winograd_tests global_descriptor_tests matcher_config_tests" \
  bash scripts/build.sh -DCGMATCH_SANITIZE=ON

phase "tests under ASan + UBSan (ctest -L unit -LE torch: the torch-free libraries)"
(cd build-asan && ctest -j"$(nproc)" -L unit -LE torch --output-on-failure --timeout 600)

phase "done"
