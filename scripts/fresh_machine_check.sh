#!/usr/bin/env bash
# Runs the README's commands on a fresh Debian machine: a clean bookworm root made with
# debootstrap (from the Debian archive this machine's apt sources name, read at run time),
# a clean clone of this checkout's HEAD and a copy of ../shared inside it, then, in a chroot:
#   1. bash scripts/run_example.sh     (install everything, build, run the main job)
#   2. bash scripts/test.sh            (the whole suite; skipped with --example-only)
# Every Debian package comes from the archive into the empty root; only the compiler cache
# ($CGMATCH_CCACHE_DIR, bind-mounted at the same path) is shared, so a rerun does not pay the
# COLMAP and cgmatch compilations again. Prints each phase's time; exits 1 on any failure,
# naming the phase. As root (debootstrap, chroot, mounts).
#
#   bash scripts/fresh_machine_check.sh [--example-only] [--keep]
# --keep leaves the root in place after a success (it is always left after a failure, for a
# look inside; the next run removes it). The root: $CGMATCH_FRESH_ROOT.
set -euo pipefail
cd "$(dirname "$0")/.."
REPO=$PWD
ROOT=${CGMATCH_FRESH_ROOT:-/var/tmp/cgmatch-fresh/root}
SUITE=${CGMATCH_FRESH_SUITE:-bookworm}
CCACHE=${CGMATCH_CCACHE_DIR:-/var/cache/cgmatch/ccache}
SHARED=${CGMATCH_SHARED_DATA:-$REPO/../shared/data}
example_only=0
keep=0
for arg in "$@"; do
  case "$arg" in
    --example-only) example_only=1 ;;
    --keep) keep=1 ;;
    *) echo "fresh_machine_check.sh: unknown argument '$arg'" >&2; exit 2 ;;
  esac
done
if [ "$(id -u)" != 0 ]; then
  echo "fresh_machine_check.sh: needs root (debootstrap, chroot, mounts)" >&2
  exit 1
fi

start=$(date +%s)
phase_start=$start
current="setup"
phase() {
  local now
  now=$(date +%s)
  [ "$current" = setup ] || echo "== fresh machine: $current took $((now - phase_start)) s"
  current=$1
  phase_start=$now
  echo "== fresh machine [$((now - start)) s]: $current"
}

mounts=()
unmount_all() {
  local i
  for ((i = ${#mounts[@]} - 1; i >= 0; i--)); do
    umount "${mounts[$i]}" 2>/dev/null || umount -l "${mounts[$i]}" 2>/dev/null || true
  done
  mounts=()
}
on_exit() {
  local rc=$?
  unmount_all
  if [ "$rc" != 0 ]; then
    echo "fresh_machine_check.sh: FAILED in phase '$current' (exit $rc) after $(( $(date +%s) - start )) s; the root is left in $ROOT" >&2
  fi
}
trap on_exit EXIT
mount_in_root() {  # mount_in_root TARGET_IN_ROOT mount-args...
  local target=$ROOT$1
  shift
  mkdir -p "$target"
  mount "$@" "$target"
  mounts+=("$target")
}

phase "host tools (debootstrap)"
if ! command -v debootstrap >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
fi
mirror=$(bash scripts/debian_archive.sh --uri)
echo "Debian archive (from this machine's apt sources): $mirror"
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
  echo "note: the checkout has uncommitted changes; the check runs the committed HEAD $(git rev-parse --short HEAD)"
fi

phase "debootstrap a clean $SUITE root"
# A root left by an earlier run may still have mounts (a killed run): they go first.
if [ -d "$ROOT" ]; then
  { grep -o " $ROOT[^ ]*" /proc/mounts || true; } | sort -r | while read -r m; do umount -l "$m" || true; done
  rm -rf --one-file-system "$ROOT"
fi
mkdir -p "$ROOT"
debootstrap --variant=minbase "$SUITE" "$ROOT" "$mirror" >"$ROOT.debootstrap.log" 2>&1 || {
  tail -20 "$ROOT.debootstrap.log" >&2
  exit 1
}
echo "apt sources in the root: $(grep -v '^#' "$ROOT/etc/apt/sources.list" | head -n1)"
cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
# No service starts inside the root.
printf '#!/bin/sh\nexit 101\n' >"$ROOT/usr/sbin/policy-rc.d"
chmod +x "$ROOT/usr/sbin/policy-rc.d"

phase "a clean clone of HEAD and a copy of ../shared"
mkdir -p "$ROOT/work"
git clone -q --no-hardlinks "$REPO" "$ROOT/work/main"
if [ -d "$SHARED" ]; then
  mkdir -p "$ROOT/work/shared"
  cp -a "$SHARED" "$ROOT/work/shared/data"
  parity=$(dirname "$SHARED")/parity
  if [ -d "$parity" ]; then cp -a "$parity" "$ROOT/work/shared/parity"; fi
else
  echo "note: no shared data at $SHARED; the tests that need it fail inside the root"
fi
mkdir -p "$CCACHE"
# The root is a mount point of its own, as / is on a machine: a private mount namespace
# (unshare, scripts/colmap4) can then be made inside the chroot.
mount --bind "$ROOT" "$ROOT"
mounts+=("$ROOT")
mount --make-private "$ROOT"
mount_in_root /proc -t proc proc
mount_in_root /dev/pts -t devpts devpts
mount_in_root /dev/shm -t tmpfs tmpfs
mount_in_root "$CCACHE" --bind "$CCACHE"

in_root() {
  chroot "$ROOT" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb \
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    CGMATCH_CCACHE_DIR="$CCACHE" /bin/bash -c "cd /work/main && $1"
}

# run_in_root LOG FILTER COMMAND: the whole output to LOG, the lines FILTER picks to the
# screen; the command's own exit status decides.
run_in_root() {
  local log=$1 filter=$2 status
  set +e
  in_root "$3" 2>&1 | tee "$log" | grep --line-buffered -E "$filter"
  status=${PIPESTATUS[0]}
  set -e
  if [ "$status" != 0 ]; then
    echo "--- last lines of $log:" >&2
    tail -40 "$log" >&2
    return 1
  fi
}

phase "README command 1: bash scripts/run_example.sh"
run_in_root "$ROOT.example.log" '^\[install_deps|^== |^\+ |^(Registered|Points|Mean re|localized|verified|map:)|rror' \
  "bash scripts/run_example.sh"
test -x "$ROOT/work/main/build/plugin/cgmatch"

if [ "$example_only" = 0 ]; then
  phase "README command 2: bash scripts/test.sh"
  run_in_root "$ROOT.test.log" '^== |tests passed|tests failed|rror' "bash scripts/test.sh"
fi

phase "done"
echo "== fresh machine: every README command passed in a clean $SUITE root in $(( $(date +%s) - start )) s (logs: $ROOT.*.log)"
unmount_all
if [ "$keep" = 0 ]; then
  rm -rf --one-file-system "$ROOT"
fi
