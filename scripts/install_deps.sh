#!/usr/bin/env bash
# Installs everything cgmatch needs on Debian bookworm, as root. Idempotent:
#  1. Debian packages (libraries, the `colmap` binary, COLMAP's build dependencies);
#  2. the COLMAP 3.8 *library*, built from Debian's own source package with GUI/CUDA/OpenGL
#     off, installed to $CGMATCH_COLMAP_PREFIX and skipped when that prefix is complete;
#  3. OpenBLAS as the system BLAS (the `colmap` package pulls in ATLAS, which is far slower).
# Works from whatever form the machine's apt sources take (scripts/debian_archive.sh).
# Compilations go through ccache ($CGMATCH_CCACHE_DIR), so a rebuild of the same source, also
# in a fresh root that shares the folder (scripts/fresh_machine_check.sh), costs minutes.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)

PREFIX=${CGMATCH_COLMAP_PREFIX:-/opt/cgmatch/colmap-3.8}
WORK=${CGMATCH_DEPS_WORK:-/var/tmp/cgmatch-deps}
export CCACHE_DIR=${CGMATCH_CCACHE_DIR:-/var/cache/cgmatch/ccache}
export DEBIAN_FRONTEND=noninteractive

phase() { echo "[install_deps $(date +%T)] $*"; }

APT_PACKAGES=(
  build-essential cmake pkg-config ccache git python3 python3-numpy python3-torch
  libopencv-dev libtorch-dev libdnnl-dev libceres-dev libeigen3-dev libsqlite3-dev sqlite3
  libgtest-dev libgmock-dev libcli11-dev nlohmann-json3-dev libspdlog-dev libhdf5-dev
  # Debian's oneDNN is built with its OpenCL GPU runtime: dnnl-config.cmake runs
  # find_package(OpenCL REQUIRED) (CL/cl.h and libOpenCL.so) and DNNL::dnnl links OpenCL::OpenCL,
  # but libdnnl-dev pulls in neither. The ICD loader's -dev package and the headers are enough.
  ocl-icd-opencl-dev opencl-c-headers
  # The Python module and its tests (pybind11; Debian's NumPy, h5py, OpenCV and pytest)
  pybind11-dev python3-dev python3-pytest python3-h5py python3-opencv
  # What hloc's modules import in the tests that drive them (SciPy's KDTree, torchvision, tqdm)
  python3-scipy python3-torchvision python3-tqdm
  libopenblas0-pthread libopenblas-pthread-dev libopenblas0-openmp
  # libc's symbols for LeakSanitizer: the one allocation it must not report (a static strdup
  # in COLMAP's PoissonRecon, scripts/lsan.supp) is named only through libc's call_init.
  libc6-dbg
  # Sharded matching over ranks (`mpirun -np N cgmatch match ...`)
  openmpi-bin libopenmpi-dev
  colmap
  # COLMAP 3.8 build dependencies (shared/docs/colmap_notes.md §2)
  libgoogle-glog-dev libflann-dev liblz4-dev libfreeimage-dev libglew-dev libmetis-dev
  libboost-program-options-dev libboost-filesystem-dev libboost-graph-dev
  libboost-system-dev libboost-test-dev dpkg-dev
)

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if ((${#missing[@]})); then
  phase "apt-get install ${#missing[@]} packages: ${missing[*]}"
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  phase "all Debian packages present"
fi

# Make OpenBLAS the BLAS/LAPACK that libtorch, OpenCV and COLMAP resolve at run time, in its
# OpenMP build: libtorch runs its own ops on libgomp's threads, and a pthread OpenBLAS adds a
# second pool whose spinning threads fight libgomp's on a 2-core machine (the coarse
# transformer of eloftr_full at 640x480 took 1060 ms with the pthread build, 365 ms with the
# OpenMP one; README "Speed and memory").
arch=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)
for alt in libblas.so.3 liblapack.so.3 libopenblas.so.0; do
  target=/usr/lib/$arch/openblas-openmp/$alt
  if [ -e "$target" ]; then
    update-alternatives --set "$alt-$arch" "$target" >/dev/null
  fi
done
phase "BLAS: $(readlink -f /usr/lib/$arch/libblas.so.3)"

if [ -f "$PREFIX/share/colmap/COLMAPConfig.cmake" ] && [ -f "$PREFIX/lib/colmap/libcolmap.a" ]; then
  phase "COLMAP library already installed in $PREFIX (skipping build)"
  exit 0
fi

phase "fetching Debian's colmap source package"
mkdir -p "$WORK/apt/lists/partial" "$WORK/src" "$WORK/apt-parts" "$WORK/apt/cache"
# A private apt configuration with deb-src entries for the Debian archive the system's own
# sources name (one-line or deb822, any file); the system's apt state is left untouched.
archive=$(bash "$HERE/debian_archive.sh")
keyring=/usr/share/keyrings/debian-archive-keyring.gpg
signed=""
[ -f "$keyring" ] && signed="[signed-by=$keyring] "
echo "$archive" | while read -r uri suite comps; do echo "deb-src ${signed}$uri $suite $comps"; done \
  > "$WORK/apt-parts/src.list"
rm -f "$WORK/apt-parts/src.sources"  # written by earlier versions of this script
phase "deb-src: $(head -n1 "$WORK/apt-parts/src.list")"
APT_OPTS=(-o "Dir::Etc::SourceList=/dev/null" -o "Dir::Etc::SourceParts=$WORK/apt-parts"
          -o "Dir::State::Lists=$WORK/apt/lists" -o "Dir::Cache=$WORK/apt/cache")
apt-get "${APT_OPTS[@]}" update -qq
src_dir=$(ls -d "$WORK"/src/colmap-3.8* 2>/dev/null | head -n1 || true)
if [ -z "$src_dir" ]; then
  (cd "$WORK/src" && apt-get "${APT_OPTS[@]}" source -qq colmap)
  src_dir=$(ls -d "$WORK"/src/colmap-3.8* | head -n1)
fi
phase "source in $src_dir"

# Library-only install: make the exe's install rule optional and allow excluding the exe.
helper="$src_dir/cmake/CMakeHelper.cmake"
grep -q 'DESTINATION bin/ OPTIONAL' "$helper" || \
  sed -i 's|install(TARGETS ${TARGET_NAME} DESTINATION bin/)|install(TARGETS ${TARGET_NAME} DESTINATION bin/ OPTIONAL)|' "$helper"
exe_cmake="$src_dir/src/exe/CMakeLists.txt"
grep -q 'EXE_ENABLED' "$exe_cmake" || cat >> "$exe_cmake" <<'CM'
option(EXE_ENABLED "Build the colmap executable" ON)
if(NOT EXE_ENABLED)
  set_target_properties(colmap_exe PROPERTIES EXCLUDE_FROM_ALL ON)
endif()
CM

# Shows a step's log only when it fails (the step's own error, not a missing file later).
quiet_or_fail() {
  local log=$1
  shift
  if ! "$@" >"$log" 2>&1; then
    tail -40 "$log" >&2
    echo "install_deps.sh: failed: $* (log: $log)" >&2
    exit 1
  fi
}

phase "configuring COLMAP (GUI/CUDA/OpenGL/CGAL off)"
quiet_or_fail "$WORK/configure.log" cmake -S "$src_dir" -B "$WORK/build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_INSTALL_PREFIX="$PREFIX" -DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache \
  -DGUI_ENABLED=OFF -DCUDA_ENABLED=OFF -DOPENGL_ENABLED=OFF -DCGAL_ENABLED=OFF \
  -DTESTS_ENABLED=OFF -DEXE_ENABLED=OFF
phase "building COLMAP library (about 10-20 min on 2 cores; minutes with a warm ccache)"
quiet_or_fail "$WORK/build.log" cmake --build "$WORK/build" -j"$(nproc)"
quiet_or_fail "$WORK/install.log" cmake --install "$WORK/build"
phase "COLMAP library installed in $PREFIX ($(ccache -s 2>/dev/null | grep -iE '^ *(cache )?hits?' | head -n1 | tr -s ' ' || true))"
