#!/usr/bin/env bash
# COLMAP 4 for the interop tests, from Debian's own packages: Debian packages COLMAP 4.2.1 in
# suite sid, which needs sid's libc, so it lives in a Debian sid root made with debootstrap
# (from the Debian archive this machine's apt sources name, read at run time) under
# $CGMATCH_COLMAP4_ROOT, beside the COLMAP 3.8 library. Idempotent: skipped when the root is
# complete. scripts/colmap4 runs `colmap` in it. As root. About 2-4 minutes and 1.3 GB.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=${CGMATCH_COLMAP4_ROOT:-/opt/cgmatch/colmap-4-sid}
MARKER=$ROOT/.cgmatch-colmap4-complete
export DEBIAN_FRONTEND=noninteractive

say() { echo "[install_colmap4 $(date +%T)] $*"; }
fail() {
  echo "install_colmap4.sh: $* (the COLMAP 4 root in $ROOT is not usable)" >&2
  exit 1
}

if [ -f "$MARKER" ] && [ -x "$ROOT/usr/bin/colmap" ]; then
  say "COLMAP 4 root complete in $ROOT ($(cat "$MARKER"))"
  exit 0
fi
[ "$(id -u)" = 0 ] || fail "needs root (debootstrap, chroot)"
if ! command -v debootstrap >/dev/null; then
  say "apt-get install debootstrap"
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends debootstrap >/dev/null; } ||
    fail "cannot install debootstrap"
fi
mirror=$(bash "$HERE/debian_archive.sh" --uri) || fail "no Debian archive in this machine's apt sources"

# A root left half-made (a killed run) starts again.
if [ -d "$ROOT" ]; then
  { grep -o " $ROOT[^ ]*" /proc/mounts || true; } | sort -r | while read -r m; do umount -l "$m" || true; done
  rm -rf --one-file-system "$ROOT"
fi
mkdir -p "$(dirname "$ROOT")"
log=$(dirname "$ROOT")/install_colmap4.log
say "debootstrap sid into $ROOT from $mirror"
debootstrap --variant=minbase sid "$ROOT" "$mirror" >"$log" 2>&1 || { tail -15 "$log" >&2; fail "debootstrap sid failed (log: $log)"; }
printf '#!/bin/sh\nexit 101\n' >"$ROOT/usr/sbin/policy-rc.d"
chmod +x "$ROOT/usr/sbin/policy-rc.d"
cp /etc/resolv.conf "$ROOT/etc/resolv.conf"
# sid's Release files carry a Valid-Until date (stable's do not); an archive that serves a
# snapshot (as a mirror frozen at a date does) would be refused as expired. The signatures
# are still checked.
echo 'Acquire::Check-Valid-Until "false";' >"$ROOT/etc/apt/apt.conf.d/99cgmatch-snapshot-archives"
say "apt-get install colmap in the root"
chroot "$ROOT" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin DEBIAN_FRONTEND=noninteractive \
  sh -c 'apt-get update -qq && apt-get install -y -qq --no-install-recommends colmap' >>"$log" 2>&1 ||
  { tail -15 "$log" >&2; fail "apt-get install colmap in the sid root failed (log: $log)"; }
version=$(chroot "$ROOT" dpkg-query -W -f='${Version}' colmap) || fail "colmap is not installed in the root"
"$HERE/colmap4" help >/dev/null 2>&1 || fail "the root's colmap does not run (scripts/colmap4 help)"
rm -f "$ROOT/var/cache/apt/archives/"*.deb
echo "colmap $version" >"$MARKER"
say "COLMAP 4 root complete in $ROOT (colmap $version)"
