#!/usr/bin/env bash
# Puts Unitree's own Python SDK (PyPI `unitree-sdk2`, the `unitree_sdk2py`
# package) on the Python binding of Cyclone DDS 0.10.2 into
# third_party/unitree-sdk2-<version>/, with a launcher bin/python that
# finds both.
#
# Why: Unitree's message classes (unitree_sdk2py.idl) are the authority on
# the layouts of the Go2's DDS messages, and its ChannelPublisher /
# ChannelSubscriber are what Unitree's tools (unitree_mujoco's Python
# simulator among them) talk through. The tests in crates/randpol-dds/tests/
# check randpol's bytes and a live exchange against them, on the robot's
# Cyclone DDS version.
#
# Why a source build: unitree-sdk2 requires cyclonedds==0.10.2, which PyPI
# has only as an sdist. It is built here against the Cyclone DDS 0.10.2 C
# library that scripts/setup-cyclonedds-c.sh unpacks from Debian's packages
# into third_party/cyclonedds-0.10.2/ (run first if missing). unitree-sdk2
# is installed with --no-deps: its other requirements (numpy,
# opencv-python) serve the camera and joystick helpers, which the tests do
# not use, and letting pip resolve them would also try to build cyclonedds
# unconfigured. Kept apart from scripts/setup-cyclonedds.sh's 11.0.1
# binding (third_party/cyclonedds-11.0.1/): the two must never share a
# PYTHONPATH.
#
# Needs: Python 3 with pip, a C compiler and Python's headers (the binding
# is a C extension), and PyPI. No root. Idempotent: when the folder's
# launcher imports both packages at the right versions, the script only
# checks and exits.

set -euo pipefail

SDK_VERSION="1.0.1"
CYCLONEDDS_VERSION="0.10.2"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEST="$ROOT/third_party/unitree-sdk2-$SDK_VERSION"
CYCLONE_C="$ROOT/third_party/cyclonedds-$CYCLONEDDS_VERSION"
PYTHON="${PYTHON:-python3}"

fail() {
    printf 'setup-unitree-sdk: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

# What the launcher reports when both packages import; the check reads
# the installed metadata and loads libddsc through the binding.
CHECK='import importlib.metadata as m, cyclonedds.domain, importlib.util as u
assert u.find_spec("unitree_sdk2py") is not None, "no unitree_sdk2py"
print(m.version("cyclonedds"), m.version("unitree_sdk2"))'
WANT="$CYCLONEDDS_VERSION $SDK_VERSION"

if [[ -e "$DEST" ]]; then
    if found="$("$DEST/bin/python" -c "$CHECK" 2>&1)" && [[ "$found" == "$WANT" ]]; then
        echo "setup-unitree-sdk: unitree-sdk2 $SDK_VERSION on cyclonedds $CYCLONEDDS_VERSION already in $DEST"
        exit 0
    fi
    fail "$DEST exists but its bin/python does not import unitree-sdk2 $SDK_VERSION on cyclonedds $CYCLONEDDS_VERSION:" \
        "$found" "Fix: rm -rf '$DEST' && make setup"
fi

command -v "$PYTHON" >/dev/null 2>&1 ||
    fail "'$PYTHON' was not found; Unitree's SDK is a Python package." \
        "Install Python 3 with pip (Debian: 'apt-get install python3 python3-pip python3-dev')," \
        "or set PYTHON=/path/to/python3, then rerun scripts/setup-unitree-sdk.sh (or 'make setup')."
"$PYTHON" -m pip --version >/dev/null 2>&1 ||
    fail "'$PYTHON -m pip' is not available." \
        "Install pip (Debian: 'apt-get install python3-pip', or '$PYTHON -m ensurepip'), then rerun."
CC="${CC:-cc}"
command -v "$CC" >/dev/null 2>&1 ||
    fail "no C compiler ('$CC'): the cyclonedds $CYCLONEDDS_VERSION binding is a C extension built from source." \
        "Install one (Debian: 'apt-get install gcc'), then rerun."
PY_INCLUDE="$("$PYTHON" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
[[ -f "$PY_INCLUDE/Python.h" ]] ||
    fail "Python's C headers are missing ($PY_INCLUDE/Python.h): the binding is a C extension." \
        "Install them (Debian: 'apt-get install python3-dev'), then rerun."

if [[ ! -f "$CYCLONE_C/root/usr/include/dds/dds.h" ]]; then
    echo "setup-unitree-sdk: Cyclone DDS $CYCLONEDDS_VERSION (C) is not in $CYCLONE_C yet; running scripts/setup-cyclonedds-c.sh"
    "$ROOT/scripts/setup-cyclonedds-c.sh"
fi
USR="$CYCLONE_C/root/usr"
TRIPLET="$("$CC" -print-multiarch 2>/dev/null || true)"
[[ -n "$TRIPLET" ]] || TRIPLET="$(uname -m)-linux-gnu"
LIB="$USR/lib/$TRIPLET"
[[ -f "$LIB/libddsc.so" && -x "$USR/bin/idlc" ]] ||
    fail "$CYCLONE_C does not hold Cyclone DDS's libddsc.so and idlc under usr/lib/$TRIPLET and usr/bin." \
        "Fix: rm -rf '$CYCLONE_C' && make setup"

mkdir -p "$ROOT/third_party"
TMP="$(mktemp -d "$ROOT/third_party/.unitree-sdk-setup.tmp.XXXXXX")"
# Built in place (the binding records CYCLONEDDS_HOME's path in itself);
# until the final check passes, any exit removes the half-built folder.
trap 'rm -rf "$TMP" "$DEST"' EXIT
mkdir -p "$DEST/bin"

# The binding's build looks for CYCLONEDDS_HOME/{include,bin,lib/libddsc.so}:
# a folder of links into Debian's tree. Debian splits the headers
# (dds/features.h sits under include/<triplet>), hence CFLAGS.
HOME_LINKS="cyclonedds-home"
mkdir -p "$DEST/$HOME_LINKS"
ln -s "$USR/include" "$DEST/$HOME_LINKS/include"
ln -s "$USR/bin" "$DEST/$HOME_LINKS/bin"
ln -s "$LIB" "$DEST/$HOME_LINKS/lib"

echo "setup-unitree-sdk: building cyclonedds==$CYCLONEDDS_VERSION from source against $CYCLONE_C"
if ! CYCLONEDDS_HOME="$DEST/$HOME_LINKS" CFLAGS="-I$USR/include/$TRIPLET" \
        "$PYTHON" -m pip install --disable-pip-version-check --no-warn-script-location \
        --no-deps --no-binary=cyclonedds --no-cache-dir --target "$DEST/site" \
        "cyclonedds==$CYCLONEDDS_VERSION" >"$TMP/pip-cyclonedds.log" 2>&1; then
    tail -n 40 "$TMP/pip-cyclonedds.log" >&2
    fail "pip could not build cyclonedds==$CYCLONEDDS_VERSION (the end of its log above)." \
        "It needs PyPI, setuptools and wheel (pip fetches them), a C compiler and Python's headers."
fi

echo "setup-unitree-sdk: installing unitree-sdk2==$SDK_VERSION (--no-deps)"
if ! "$PYTHON" -m pip install --disable-pip-version-check --no-warn-script-location \
        --no-deps --only-binary=:all: --target "$DEST/site" \
        "unitree-sdk2==$SDK_VERSION" >"$TMP/pip-unitree.log" 2>&1; then
    cat "$TMP/pip-unitree.log" >&2
    fail "pip could not install unitree-sdk2==$SDK_VERSION (log above)."
fi

# The launcher. LD_LIBRARY_PATH: libddsc finds libiceoryx_binding_c
# through its own RUNPATH, but RUNPATH does not carry over to that
# library's own dependencies (libiceoryx_posh, _hoofs, _platform), so
# the loader must be told where Debian's tree is.
PY_ABS="$(command -v "$PYTHON")"
cat >"$DEST/bin/python" <<EOF
#!/usr/bin/env bash
# Written by scripts/setup-unitree-sdk.sh: Python with Unitree's SDK
# $SDK_VERSION on Cyclone DDS $CYCLONEDDS_VERSION (and nothing of the 11.0.1 binding).
# PYTHONPATH entries given by the caller come after the SDK's.
here="\$(cd "\$(dirname "\${BASH_SOURCE[0]}")/.." && pwd)"
export CYCLONEDDS_HOME="\$here/$HOME_LINKS"
export LD_LIBRARY_PATH="\$here/$HOME_LINKS/lib\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
export PYTHONPATH="\$here/site\${PYTHONPATH:+:\$PYTHONPATH}"
exec "$PY_ABS" "\$@"
EOF
chmod +x "$DEST/bin/python"

found="$("$DEST/bin/python" -c "$CHECK" 2>&1)" ||
    fail "the installed packages do not import:" "$found"
[[ "$found" == "$WANT" ]] ||
    fail "installed cyclonedds/unitree-sdk2 '$found', not '$WANT'."
trap 'rm -rf "$TMP"' EXIT
echo "setup-unitree-sdk: installed unitree-sdk2 $SDK_VERSION on cyclonedds $CYCLONEDDS_VERSION into $DEST"
