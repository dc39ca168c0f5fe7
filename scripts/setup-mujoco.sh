#!/usr/bin/env bash
# Puts MuJoCo's C library and headers into third_party/mujoco-<version>/ so
# that cargo can link mujoco-rs against it (see .cargo/config.toml).
#
# Why a PyPI wheel: the official release tarballs live on GitHub, which some
# of our machines cannot reach, while PyPI (or a local wheel mirror that pip
# is configured for) is available everywhere we build. The wheel carries the
# same libmujoco.so.<version> and the C headers.
#
# Why exactly 3.17.0: mujoco-rs 7.0.0+mj-3.17.0 generated its FFI bindings
# from the 3.17.0 headers and panics at the first model load if the linked
# library reports another version. PyPI's newest release is newer, so the pin
# must stay exact.
#
# Idempotent: when the folder is already complete and the library reports
# the right version, the script only checks and exits (well under a second).

set -euo pipefail

MUJOCO_VERSION="3.17.0"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST="$ROOT/third_party/mujoco-$MUJOCO_VERSION"
LIBFILE="libmujoco.so.$MUJOCO_VERSION"
PYTHON="${PYTHON:-python3}"

fail() {
    printf 'setup-mujoco: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

# Asks the library itself for its version, as mujoco-rs will at run time,
# rather than trusting the file name. Prints the version string.
library_version() {
    "$PYTHON" - "$1" <<'EOF'
import ctypes, sys
lib = ctypes.CDLL(sys.argv[1])
lib.mj_versionString.restype = ctypes.c_char_p
print(lib.mj_versionString().decode())
EOF
}

command -v "$PYTHON" >/dev/null 2>&1 ||
    fail "'$PYTHON' was not found; it is needed to download the MuJoCo wheel." \
        "Install Python 3 with pip (e.g. 'apt-get install python3 python3-pip')," \
        "or set PYTHON=/path/to/python3, then rerun scripts/setup-mujoco.sh (or 'make setup')."

if [[ "$(uname -s)" != "Linux" ]]; then
    fail "this script only knows the Linux wheel layout (libmujoco.so.*), found $(uname -s)."
fi

# ---- Fast path: already unpacked ------------------------------------------
if [[ -e "$DEST" ]]; then
    if [[ -f "$DEST/lib/$LIBFILE" && -e "$DEST/lib/libmujoco.so" && -f "$DEST/include/mujoco/mujoco.h" ]]; then
        # Check the name the linker and the loader actually resolve.
        if ! found="$(library_version "$DEST/lib/libmujoco.so" 2>&1)"; then
            fail "$DEST/lib/libmujoco.so exists but cannot be loaded:" "$found" \
                "Fix: rm -rf '$DEST' && make setup"
        fi
        if [[ "$found" != "$MUJOCO_VERSION" ]]; then
            fail "$DEST/lib/libmujoco.so is MuJoCo $found, but mujoco-rs needs exactly $MUJOCO_VERSION." \
                "Fix: rm -rf '$DEST' && make setup"
        fi
        echo "setup-mujoco: MuJoCo $MUJOCO_VERSION already in $DEST"
        exit 0
    fi
    fail "$DEST is incomplete (expected lib/$LIBFILE, lib/libmujoco.so and include/mujoco/mujoco.h)." \
        "Fix: rm -rf '$DEST' && make setup"
fi

# ---- Download -------------------------------------------------------------
"$PYTHON" -m pip --version >/dev/null 2>&1 ||
    fail "'$PYTHON -m pip' is not available." \
        "Install pip (e.g. 'apt-get install python3-pip' or '$PYTHON -m ensurepip')," \
        "then rerun scripts/setup-mujoco.sh (or 'make setup')."

mkdir -p "$ROOT/third_party"
TMP="$(mktemp -d "$ROOT/third_party/.mujoco-setup.tmp.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT

echo "setup-mujoco: downloading the mujoco==$MUJOCO_VERSION wheel with pip"
# --only-binary: a source build would need a C++ toolchain and take minutes;
# we only want the prebuilt shared library. --no-deps: numpy etc. are Python
# runtime needs, not ours.
if ! "$PYTHON" -m pip download --no-deps --only-binary=:all: \
        "mujoco==$MUJOCO_VERSION" -d "$TMP/wheel" >"$TMP/pip.log" 2>&1; then
    cat "$TMP/pip.log" >&2
    fail "pip could not download mujoco==$MUJOCO_VERSION (log above)." \
        "Check network access to PyPI (or your pip index / find-links configuration)." \
        "A wheel must exist for this Python and platform: $("$PYTHON" -c 'import platform,sys; print(platform.machine(), "Python", sys.version.split()[0])')." \
        "Alternatively download the wheel by hand into a folder and run:" \
        "  PIP_FIND_LINKS=/that/folder PIP_NO_INDEX=1 scripts/setup-mujoco.sh"
fi

shopt -s nullglob
wheels=("$TMP"/wheel/mujoco-"$MUJOCO_VERSION"-*.whl)
shopt -u nullglob
[[ ${#wheels[@]} -eq 1 ]] ||
    fail "expected one mujoco-$MUJOCO_VERSION wheel in the download, found ${#wheels[@]}."

# ---- Unpack into a staging folder, then move it into place ----------------
# Staging keeps an interrupted run from leaving a half-filled $DEST behind,
# which the fast path above would otherwise report as incomplete.
STAGE="$TMP/mujoco-$MUJOCO_VERSION"
"$PYTHON" - "${wheels[0]}" "$STAGE" "$LIBFILE" <<'EOF'
import os, shutil, sys, zipfile
wheel, stage, libfile = sys.argv[1:4]
lib_dir = os.path.join(stage, "lib")
inc_dir = os.path.join(stage, "include", "mujoco")
os.makedirs(lib_dir)
os.makedirs(inc_dir)
with zipfile.ZipFile(wheel) as z:
    names = z.namelist()
    if f"mujoco/{libfile}" not in names:
        sys.exit(f"wheel has no mujoco/{libfile}")
    # Only the public C API headers (top level of include/mujoco); the
    # experimental C++ subfolders are of no use to the Rust bindings.
    headers = [n for n in names
               if n.startswith("mujoco/include/mujoco/") and n.count("/") == 3 and n.endswith(".h")]
    if "mujoco/include/mujoco/mujoco.h" not in headers:
        sys.exit("wheel has no mujoco/include/mujoco/mujoco.h")
    members = [(f"mujoco/{libfile}", os.path.join(lib_dir, libfile))]
    members += [(h, os.path.join(inc_dir, os.path.basename(h))) for h in headers]
    for src, dst in members:
        with z.open(src) as fin, open(dst, "wb") as fout:
            shutil.copyfileobj(fin, fout)
os.chmod(os.path.join(lib_dir, libfile), 0o755)
EOF
# mujoco-rs's build script looks for the unversioned name libmujoco.so in
# MUJOCO_DYNAMIC_LINK_DIR; the linker then records the library's soname
# (libmujoco.so.3.17.0), which is the file the loader looks for at run time.
ln -s "$LIBFILE" "$STAGE/lib/libmujoco.so"

found="$(library_version "$STAGE/lib/libmujoco.so")" ||
    fail "the unpacked library cannot be loaded (see above)."
[[ "$found" == "$MUJOCO_VERSION" ]] ||
    fail "the downloaded wheel holds MuJoCo $found, not $MUJOCO_VERSION."

mv "$STAGE" "$DEST"
echo "setup-mujoco: installed MuJoCo $MUJOCO_VERSION into $DEST"
