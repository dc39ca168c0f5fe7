#!/usr/bin/env bash
# apt-install.sh TAG PACKAGE...: installs Debian packages as root for the
# setup scripts (TAG names the caller in messages). Tries the machine's
# package lists first and refreshes them (apt-get update) only when that
# fails, so an up-to-date machine spends no time on the network; on failure
# it prints the end of apt-get's log and exits 1.

set -euo pipefail
tag="$1"
shift

log="$(mktemp)"
trap 'rm -f "$log"' EXIT
install() {
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "$@" >>"$log" 2>&1
}
echo "$tag: installing $* (apt-get, as root)"
if ! install "$@"; then
    echo "$tag: refreshing the package lists (apt-get update)"
    apt-get update >>"$log" 2>&1 || true
    if ! install "$@"; then
        tail -n 30 "$log" >&2
        printf '%s: error: apt-get could not install %s (log above).\n' "$tag" "$*" >&2
        exit 1
    fi
fi
