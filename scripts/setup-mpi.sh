#!/usr/bin/env bash
# Makes sure the machine can build and run randpol's data-parallel training
# (`mpirun -np N randpol train ...`, the `mpi` cargo feature):
#   - Open MPI's headers and library (libopenmpi-dev) and its launcher
#     (openmpi-bin: mpirun), which the `mpi` crate builds and links against;
#   - libclang (libclang-dev), with which that crate's build generates its
#     bindings to mpi.h.
#
# System packages, like the rendering ones: as root the script installs
# what is missing with apt-get; otherwise it names the packages (a warning:
# the build without the feature, and everything else, needs none of them).
# `scripts/have-mpi.sh` tells `make test` whether the MPI tests can run.
#
# Idempotent: when everything is present, it only checks and exits.

set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"

fail() {
    printf 'setup-mpi: error: %s\n' "$1" >&2
    shift
    for line in "$@"; do printf '  %s\n' "$line" >&2; done
    exit 1
}

todo="$("$here/have-mpi.sh" --missing)"
if [[ -z "$todo" ]]; then
    echo "setup-mpi: Open MPI (mpirun, mpi.h) and libclang are present"
    exit 0
fi

if [[ "$(id -u)" != 0 ]]; then
    printf 'setup-mpi: warning: missing system packages for MPI training: %s\n' "$todo" >&2
    printf '  Install them (Debian/Ubuntu: sudo apt-get install %s).\n' "$todo" >&2
    printf '  Until then `make test` skips the MPI tests and `--features mpi` does not build.\n' >&2
    exit 0
fi
command -v apt-get >/dev/null 2>&1 ||
    fail "missing: $todo, and no apt-get to install them with." \
        "Install an MPI library with its headers and mpirun (Open MPI or MPICH) and libclang."

# shellcheck disable=SC2086 # one word per package
"$here/apt-install.sh" setup-mpi $todo
todo="$("$here/have-mpi.sh" --missing)"
[[ -z "$todo" ]] || fail "still missing after apt-get: $todo"
echo "setup-mpi: installed; Open MPI (mpirun, mpi.h) and libclang are present"
