#!/usr/bin/env bash
# Prints the Debian archive this machine's apt sources name, as "URI SUITE COMPONENTS" lines
# (one per entry of the release's main suite), whatever form the sources take: the classic
# one-line /etc/apt/sources.list, one-line *.list files, or deb822 *.sources files, any name.
#   scripts/debian_archive.sh            every entry of the main suite (e.g. bookworm)
#   scripts/debian_archive.sh --uri      the first entry's URI only (for debootstrap)
# The suite is the running release's codename (/etc/os-release, or $CGMATCH_DEBIAN_SUITE).
# Nothing here names a host: the address is read from the machine at run time.
set -euo pipefail

suite=${CGMATCH_DEBIAN_SUITE:-$(. /etc/os-release && echo "${VERSION_CODENAME:-}")}
root=${CGMATCH_APT_ROOT:-}   # read another root's sources (tests)
if [ -z "$suite" ]; then
  echo "debian_archive.sh: cannot tell the Debian release (no VERSION_CODENAME in /etc/os-release)" >&2
  exit 1
fi

files=()
[ -f "$root/etc/apt/sources.list" ] && files+=("$root/etc/apt/sources.list")
for f in "$root"/etc/apt/sources.list.d/*.list "$root"/etc/apt/sources.list.d/*.sources; do
  [ -f "$f" ] && files+=("$f")
done

entries() {
  local f
  for f in "${files[@]}"; do
    case "$f" in
      *.sources)
        # deb822: stanzas separated by blank lines; continuation lines (a leading blank,
        # e.g. an inline Signed-By key) are skipped.
        awk '
          function flush() {
            if (types ~ /(^| )deb( |$)/ && enabled != "no" && uris != "") {
              n = split(uris, u, " "); m = split(suites, s, " ")
              for (i = 1; i <= n; i++) for (j = 1; j <= m; j++) print u[i], s[j], comps
            }
            types = ""; uris = ""; suites = ""; comps = ""; enabled = ""
          }
          /^[ \t]*$/ { flush(); next }
          /^[ \t]/ { next }
          /^#/ { next }
          {
            key = tolower($1); sub(/:$/, "", key); $1 = ""; sub(/^ +/, ""); val = $0
            if (key == "types") types = val
            else if (key == "uris") uris = val
            else if (key == "suites") suites = val
            else if (key == "components") comps = val
            else if (key == "enabled") enabled = tolower(val)
          }
          END { flush() }' "$f"
        ;;
      *)
        # One-line: "deb [options] URI SUITE COMPONENT...".
        awk '
          $1 == "deb" {
            i = 2
            if ($i ~ /^\[/) { while (i <= NF && $i !~ /\]$/) i++; i++ }
            uri = $i; suite = $(i + 1); comps = ""
            for (k = i + 2; k <= NF; k++) comps = comps (comps == "" ? "" : " ") $k
            print uri, suite, comps
          }' "$f"
        ;;
    esac
  done
}

# The release's own suite with its main component (not -updates/-security, nor a
# third-party repository that happens to use the codename with other components).
found=$(entries | awk -v suite="$suite" '$2 == suite && (" " $0 " ") ~ / main / { sub(/\/+$/, "", $1); print }' | awk '!seen[$0]++')
if [ -z "$found" ]; then
  echo "debian_archive.sh: no '$suite main' entry in the apt sources (${files[*]:-none found})" >&2
  exit 1
fi
if [ "${1:-}" = "--uri" ]; then
  echo "$found" | head -n1 | cut -d' ' -f1
else
  echo "$found"
fi
