#!/usr/bin/env bash
# Puts Eclipse Cyclone DDS 0.10.2, the version on the Go2, into
# third_party/cyclonedds-0.10.2/ and builds the C test peer on it
# (scripts/dds/c-peer: the robot's side of the transport test, in C as
# Unitree's SDK uses Cyclone).
#
# Why: the robot speaks Cyclone 0.10.2, and the Python binding of that
# release has no wheel (scripts/setup-cyclonedds.sh installs 11.0.1 for
# the Python peers). Debian ships 0.10.2 as packages (cyclonedds-dev,
# libddsc0debian and their iceoryx dependencies). They are fetched with
# `apt-get download` and unpacked with `dpkg-deb -x` into the ignored
# third_party/ folder: nothing is installed into the system, and no root
# is needed where the package lists are present.
#
# Needs: apt-get and dpkg-deb (Debian or a derivative with these packages,
# e.g. Debian 12), a C compiler (cc). Idempotent: when the peer is built
# from the current sources, the script only checks and exits.

set -euo pipefail

VERSION="0.10.2"
PACKAGES=(cyclonedds-dev cyclonedds-tools libddsc0debian libcycloneddsidl0
    libiceoryx-binding-c2 libiceoryx-binding-c-dev libiceoryx-hoofs2
    libiceoryx-posh2 libiceoryx-platform2)
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST="$ROOT/third_party/cyclonedds-$VERSION"
SRC="$ROOT/scripts/dds/c-peer"
PEER="$DEST/bin/lowlevel-peer"

fail() {
    printf 'setup-cyclonedds-c: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

if [[ -x "$PEER" && "$PEER" -nt "$SRC/peer.c" && "$PEER" -nt "$SRC/unitree_go.idl" &&
    "$PEER" -nt "${BASH_SOURCE[0]}" ]]; then
    echo "setup-cyclonedds-c: Cyclone DDS $VERSION and its C peer already in $DEST"
    exit 0
fi

for tool in apt-get dpkg-deb; do
    command -v "$tool" >/dev/null 2>&1 ||
        fail "'$tool' was not found: Cyclone DDS $VERSION comes from Debian's packages." \
            "On Debian 12 this script fetches: ${PACKAGES[*]}." \
            "Elsewhere, build Cyclone DDS $VERSION from source and compile scripts/dds/c-peer against it into $PEER."
done
CC="${CC:-cc}"
command -v "$CC" >/dev/null 2>&1 ||
    fail "no C compiler ('$CC'): install one (Debian: 'apt-get install gcc'), then rerun."
TRIPLET="$("$CC" -print-multiarch 2>/dev/null || true)"
[[ -n "$TRIPLET" ]] || TRIPLET="$(uname -m)-linux-gnu"

mkdir -p "$ROOT/third_party"
TMP="$(mktemp -d "$ROOT/third_party/.cyclonedds-c-setup.tmp.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
STAGE="$TMP/cyclonedds-$VERSION"
mkdir -p "$TMP/debs" "$STAGE/bin" "$STAGE/gen"

echo "setup-cyclonedds-c: fetching ${PACKAGES[*]}"
if ! (cd "$TMP/debs" && apt-get download "${PACKAGES[@]}") >"$TMP/apt.log" 2>&1; then
    if [[ "$(id -u)" == 0 ]]; then
        echo "setup-cyclonedds-c: refreshing the package lists (apt-get update)"
        apt-get update >>"$TMP/apt.log" 2>&1 || true
    fi
    (cd "$TMP/debs" && apt-get download "${PACKAGES[@]}") >>"$TMP/apt.log" 2>&1 || {
        cat "$TMP/apt.log" >&2
        fail "apt-get could not download the packages (log above)." \
            "They are in Debian 12 (bookworm) main; as root, 'apt-get update' refreshes the lists."
    }
fi
for deb in "$TMP"/debs/*.deb; do
    dpkg-deb -x "$deb" "$STAGE/root"
done
LIB="$STAGE/root/usr/lib/$TRIPLET"
# libddsc's RUNPATH is $ORIGIN/../lib/<triplet>, which resolves inside
# usr/lib/ only when usr/lib/lib is usr/lib itself. The iceoryx libraries
# below it have none: the peer's RPATH (not RUNPATH, hence
# --disable-new-dtags) finds them.
ln -sfn . "$STAGE/root/usr/lib/lib"
found="$(sed -n 's/^#define DDS_VERSION "\(.*\)"/\1/p' "$STAGE/root/usr/include/dds/version.h")"
[[ "$found" == "$VERSION" ]] ||
    fail "the packages hold Cyclone DDS '$found', not $VERSION."

echo "setup-cyclonedds-c: compiling the C peer on Cyclone DDS $VERSION"
(cd "$STAGE/gen" && LD_LIBRARY_PATH="$LIB" "$STAGE/root/usr/bin/idlc" "$SRC/unitree_go.idl") ||
    fail "idlc could not compile $SRC/unitree_go.idl."
"$CC" -O2 -Wall -Werror -I"$STAGE/gen" -I"$STAGE/root/usr/include" \
    -I"$STAGE/root/usr/include/$TRIPLET" "$SRC/peer.c" "$STAGE/gen/unitree_go.c" \
    -L"$LIB" -l:libddsc.so.0debian -Wl,-rpath-link,"$LIB" \
    -Wl,--disable-new-dtags,-rpath,"$DEST/root/usr/lib/$TRIPLET" -o "$STAGE/bin/lowlevel-peer" \
    >"$TMP/cc.log" 2>&1 || {
    tail -n 30 "$TMP/cc.log" >&2
    fail "the C peer did not compile (the end of the compiler's output above)."
}

rm -rf "$DEST"
mv "$STAGE" "$DEST"
# The peer's rpath names $DEST; check that it starts from there.
"$PEER" --help >/dev/null 2>&1 || [[ $? == 2 ]] ||
    fail "$PEER does not start (missing libraries?): $(ldd "$PEER" | grep 'not found' || true)"
echo "setup-cyclonedds-c: built $PEER on Cyclone DDS $VERSION"
