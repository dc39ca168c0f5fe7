#!/usr/bin/env bash
# Makes sure the machine can draw and encode what `randpol play`, `randpol
# bench render` and the report's clips need:
#   - OpenGL over EGL without a display: libEGL (glvnd), Mesa's EGL vendor
#     and its software rasterizer (llvmpipe), for machines without a GPU;
#     the renderer loads them at run time, nothing links against them;
#   - the ffmpeg program, which encodes the MP4s (H.264);
#   - Xvfb and xdotool, with which the viewer's test opens a real window on
#     a virtual X server and presses keys in it.
#
# These are system packages, not files we can unpack into third_party/:
# Mesa finds its drivers and vendor files at fixed system paths. As root,
# the script installs what is missing with apt-get; otherwise it names
# the packages (a warning: nothing else in randpol needs them).
#
# Idempotent: when everything is present, it only checks and exits.

set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"

PACKAGES=(libegl1 libegl-mesa0 libgl1-mesa-dri ffmpeg xvfb xdotool)

fail() {
    printf 'setup-render: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

# Not `ldconfig -p | grep -q`: grep's early exit kills ldconfig with
# SIGPIPE, which pipefail turns into "missing".
# ldconfig lives in /sbin, which an ordinary user's PATH may lack.
LDCONFIG="$(command -v ldconfig || echo /sbin/ldconfig)"
LIBS="$("$LDCONFIG" -p 2>/dev/null || true)"
have_lib() { [[ "$LIBS" == *"$1"* ]]; }

missing() {
    local out=()
    have_lib 'libEGL.so.1 ' || out+=(libegl1)
    have_lib 'libEGL_mesa.so.0 ' || out+=(libegl-mesa0)
    compgen -G '/usr/lib/*/dri/swrast_dri.so' >/dev/null ||
        compgen -G '/usr/lib/dri/swrast_dri.so' >/dev/null || out+=(libgl1-mesa-dri)
    command -v ffmpeg >/dev/null 2>&1 || out+=(ffmpeg)
    command -v Xvfb >/dev/null 2>&1 || out+=(xvfb)
    command -v xdotool >/dev/null 2>&1 || out+=(xdotool)
    echo "${out[@]:-}"
}

todo="$(missing)"
if [[ -z "$todo" ]]; then
    echo "setup-render: EGL, Mesa's software GL, ffmpeg, Xvfb and xdotool are present"
    exit 0
fi

if [[ "$(id -u)" != 0 ]]; then
    # A warning, not a failure: training, evaluation and export need none
    # of these, so the rest of the setup goes on.
    printf 'setup-render: warning: missing system packages for rendering and video: %s\n' "$todo" >&2
    printf '  Install them (Debian/Ubuntu: sudo apt-get install %s).\n' "$todo" >&2
    printf '  Until then play, bench render and the report clips fail naming them, and the render tests fail.\n' >&2
    exit 0
fi
command -v apt-get >/dev/null 2>&1 ||
    fail "missing: $todo, and no apt-get to install them with." \
        "Install the equivalents of Debian's ${PACKAGES[*]} (EGL, Mesa's EGL and DRI drivers, ffmpeg)."

# shellcheck disable=SC2086 # one word per package
"$here/apt-install.sh" setup-render $todo
LIBS="$("$LDCONFIG" -p 2>/dev/null || true)"
todo="$(missing)"
[[ -z "$todo" ]] || fail "still missing after apt-get: $todo"
echo "setup-render: installed; EGL, Mesa's software GL, ffmpeg, Xvfb and xdotool are present"
