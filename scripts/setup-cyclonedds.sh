#!/usr/bin/env bash
# Puts Eclipse Cyclone DDS's Python binding (PyPI `cyclonedds`, whose wheel
# carries the C library libddsc) into third_party/cyclonedds-<version>/.
#
# Why: the Go2 and Unitree's SDKs speak DDS through Cyclone DDS. The tests
# of randpol's DDS transport and wire format check our bytes and our
# discovery against a real Cyclone, not against our own code talking to
# itself: scripts/dds/golden.py writes reference samples with it, and
# scripts/dds/peer.py is the Cyclone participant the loopback tests talk to.
#
# Why 11.0.1: it is the only release with a prebuilt wheel for CPython
# 3.10+ on x86-64 Linux (0.10.x, the robot's own version, is source-only
# and needs a Cyclone C build). The wire format of the Go2's @final types
# is XCDR1 in both. The robot's 0.10.2 itself is tested through a C peer
# on Debian's packages (scripts/setup-cyclonedds-c.sh).
#
# Installed with `pip install --target` into the project's ignored
# third_party/ folder: nothing goes into the system or user site-packages.
# Tests find it through PYTHONPATH (see crates/randpol-dds/tests/).
#
# Idempotent: when the folder imports and reports the right version, the
# script only checks and exits.

set -euo pipefail

CYCLONEDDS_VERSION="11.0.1"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST="$ROOT/third_party/cyclonedds-$CYCLONEDDS_VERSION"
PYTHON="${PYTHON:-python3}"

fail() {
    printf 'setup-cyclonedds: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

installed_version() {
    PYTHONPATH="$1" "$PYTHON" -c 'import importlib.metadata as m, cyclonedds.domain; print(m.version("cyclonedds"))'
}

command -v "$PYTHON" >/dev/null 2>&1 ||
    fail "'$PYTHON' was not found; the Cyclone DDS test peer is a Python program." \
        "Install Python 3.10 or newer with pip (e.g. 'apt-get install python3 python3-pip')," \
        "or set PYTHON=/path/to/python3, then rerun scripts/setup-cyclonedds.sh (or 'make setup')."

if [[ -e "$DEST" ]]; then
    if found="$(installed_version "$DEST" 2>&1)" && [[ "$found" == "$CYCLONEDDS_VERSION" ]]; then
        echo "setup-cyclonedds: Cyclone DDS $CYCLONEDDS_VERSION already in $DEST"
        exit 0
    fi
    fail "$DEST exists but does not import cyclonedds $CYCLONEDDS_VERSION:" "$found" \
        "Fix: rm -rf '$DEST' && make setup"
fi

"$PYTHON" -m pip --version >/dev/null 2>&1 ||
    fail "'$PYTHON -m pip' is not available." \
        "Install pip (e.g. 'apt-get install python3-pip' or '$PYTHON -m ensurepip'), then rerun."

mkdir -p "$ROOT/third_party"
TMP="$(mktemp -d "$ROOT/third_party/.cyclonedds-setup.tmp.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
STAGE="$TMP/cyclonedds-$CYCLONEDDS_VERSION"

echo "setup-cyclonedds: installing cyclonedds==$CYCLONEDDS_VERSION with pip into $DEST"
# --only-binary: a source build needs a Cyclone C tree and cmake. The
# package's dependencies (rich-click and what it pulls in) serve its
# command-line tools; they are small and installed alongside.
if ! "$PYTHON" -m pip install --disable-pip-version-check --no-warn-script-location \
        --only-binary=:all: --target "$STAGE" "cyclonedds==$CYCLONEDDS_VERSION" >"$TMP/pip.log" 2>&1; then
    cat "$TMP/pip.log" >&2
    fail "pip could not install cyclonedds==$CYCLONEDDS_VERSION (log above)." \
        "It needs network access to PyPI and a wheel for this platform:" \
        "$("$PYTHON" -c 'import platform,sys; print(platform.machine(), "Python", sys.version.split()[0])') (11.0.1 has wheels for CPython 3.10+ on x86-64 and aarch64 Linux)."
fi

found="$(installed_version "$STAGE" 2>&1)" ||
    fail "the installed package does not import:" "$found"
[[ "$found" == "$CYCLONEDDS_VERSION" ]] ||
    fail "pip installed cyclonedds $found, not $CYCLONEDDS_VERSION."

mv "$STAGE" "$DEST"
echo "setup-cyclonedds: installed Cyclone DDS $CYCLONEDDS_VERSION into $DEST"
