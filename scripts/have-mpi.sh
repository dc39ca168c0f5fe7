#!/usr/bin/env bash
# Exit status 0 when the machine can build and run the `mpi` feature
# (mpirun, mpi.h, libclang); with --missing, prints the Debian packages
# that are not there instead (empty when none).
set -euo pipefail
LDCONFIG="$(command -v ldconfig || echo /sbin/ldconfig)"
LIBS="$("$LDCONFIG" -p 2>/dev/null || true)"
out=()
command -v mpirun >/dev/null 2>&1 || out+=(openmpi-bin)
compgen -G '/usr/lib/*/openmpi/include/mpi.h' >/dev/null ||
    compgen -G '/usr/include/*/mpi.h' >/dev/null ||
    [[ -e /usr/include/mpi.h ]] || out+=(libopenmpi-dev)
# bindgen loads libclang itself (libclang.so, libclang-14.so.1, ...), not
# the C++ interface libclang-cpp that some toolchains bring along.
grep -Eq '(^|[[:space:]])libclang(-[0-9.]+)?\.so' <<<"$LIBS" || out+=(libclang-dev)
if [[ "${1:-}" == --missing ]]; then
    echo "${out[@]:-}"
    exit 0
fi
[[ ${#out[@]} -eq 0 ]]
