#!/usr/bin/env bash
# Regenerates crates/randpol-go2-sdk/tests/golden/ with a real Cyclone DDS
# (installed by scripts/setup-cyclonedds.sh). See golden.py.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
"$ROOT/scripts/setup-cyclonedds.sh" >/dev/null
export PYTHONPATH="$ROOT/third_party/cyclonedds-11.0.1:$ROOT/scripts/dds"
exec "${PYTHON:-python3}" "$ROOT/scripts/dds/golden.py" "$ROOT/crates/randpol-go2-sdk/tests/golden"
