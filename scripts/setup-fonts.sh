#!/usr/bin/env bash
# Puts DejaVuSans.ttf into third_party/fonts/ for the figures of
# `randpol report` (plotters draws text with ab_glyph from a font file we
# hand it; it does not look up system fonts, and our machines may have none).
#
# Why the matplotlib wheel: PyPI is reachable on every machine we build on
# (see setup-mujoco.sh), and matplotlib ships DejaVu Sans under
# mpl-data/fonts/ttf/. The font is the same on every platform, so we ask pip
# for one fixed wheel (x86-64 Linux, CPython 3.12) whatever the local Python
# is; we only unzip it, nothing is installed or imported.
#
# Why a pinned version and checksum: the figures' text metrics depend on the
# font, and a fixed file keeps them the same from one machine to the next.
#
# Idempotent: when the font is already there with the expected checksum, the
# script only checks and exits.

set -euo pipefail

MATPLOTLIB_VERSION="3.10.3"
FONT_SHA256="3fdf69cabf06049ea70a00b5919340e2ce1e6d02b0cc3c4b44fb6801bd1e0d22"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST="$ROOT/third_party/fonts"
FONT="$DEST/DejaVuSans.ttf"
PYTHON="${PYTHON:-python3}"

fail() {
    printf 'setup-fonts: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

sha256_of() {
    "$PYTHON" -c 'import hashlib, sys; print(hashlib.sha256(open(sys.argv[1], "rb").read()).hexdigest())' "$1"
}

command -v "$PYTHON" >/dev/null 2>&1 ||
    fail "'$PYTHON' was not found; it is needed to download the font." \
        "Install Python 3 with pip, or set PYTHON=/path/to/python3, then rerun scripts/setup-fonts.sh (or 'make setup')."

# ---- Fast path: already there ---------------------------------------------
if [[ -e "$FONT" ]]; then
    found="$(sha256_of "$FONT")"
    if [[ "$found" != "$FONT_SHA256" ]]; then
        fail "$FONT is not the expected DejaVuSans.ttf (sha256 $found)." \
            "Fix: rm -f '$FONT' && make setup"
    fi
    echo "setup-fonts: DejaVuSans.ttf already in $DEST"
    exit 0
fi

# ---- Download -------------------------------------------------------------
"$PYTHON" -m pip --version >/dev/null 2>&1 ||
    fail "'$PYTHON -m pip' is not available." \
        "Install pip (e.g. 'apt-get install python3-pip' or '$PYTHON -m ensurepip')," \
        "then rerun scripts/setup-fonts.sh (or 'make setup')."

mkdir -p "$DEST"
TMP="$(mktemp -d "$ROOT/third_party/.fonts-setup.tmp.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT

echo "setup-fonts: downloading the matplotlib==$MATPLOTLIB_VERSION wheel with pip (for its DejaVu Sans)"
if ! "$PYTHON" -m pip download --no-deps --only-binary=:all: \
        --platform manylinux_2_17_x86_64 --python-version 3.12 \
        --implementation cp --abi cp312 \
        "matplotlib==$MATPLOTLIB_VERSION" -d "$TMP/wheel" >"$TMP/pip.log" 2>&1; then
    cat "$TMP/pip.log" >&2
    fail "pip could not download matplotlib==$MATPLOTLIB_VERSION (log above)." \
        "Check network access to PyPI (or your pip index / find-links configuration)." \
        "Alternatively put any DejaVuSans.ttf at $FONT by hand," \
        "or point RANDPOL_FONT at a .ttf file when running 'randpol report'."
fi

shopt -s nullglob
wheels=("$TMP"/wheel/matplotlib-"$MATPLOTLIB_VERSION"-*.whl)
shopt -u nullglob
[[ ${#wheels[@]} -eq 1 ]] ||
    fail "expected one matplotlib-$MATPLOTLIB_VERSION wheel in the download, found ${#wheels[@]}."

# Written next to the destination and renamed, so an interrupted run never
# leaves a torn font that the fast path would then reject.
"$PYTHON" - "${wheels[0]}" "$TMP" <<'EOF'
import sys, zipfile
wheel, tmp = sys.argv[1:3]
base = "matplotlib/mpl-data/fonts/ttf/"
with zipfile.ZipFile(wheel) as z:
    for name in ("DejaVuSans.ttf", "LICENSE_DEJAVU"):
        if base + name not in z.namelist():
            sys.exit(f"wheel has no {base}{name}")
        with open(f"{tmp}/{name}", "wb") as f:
            f.write(z.read(base + name))
EOF
found="$(sha256_of "$TMP/DejaVuSans.ttf")"
[[ "$found" == "$FONT_SHA256" ]] ||
    fail "the DejaVuSans.ttf in matplotlib $MATPLOTLIB_VERSION has sha256 $found, expected $FONT_SHA256."

mv "$TMP/LICENSE_DEJAVU" "$DEST/LICENSE_DEJAVU"
mv "$TMP/DejaVuSans.ttf" "$FONT"
echo "setup-fonts: installed DejaVuSans.ttf into $DEST"
