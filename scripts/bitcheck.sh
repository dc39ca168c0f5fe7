#!/usr/bin/env bash
# Bit-for-bit check: 3 iterations (1024 envs, seed 1) of three presets under
# an older binary (old preset names) and this build (new names), compared on
# every metrics.csv column but the timings; then this build against the
# committed docs/results/reference/seed1. Used for the refactors of issue 13.
set -uo pipefail
cd "$(dirname "$0")/.."
NEW=${NEW:-./target/release/randpol}; OLD=${1:?usage: scripts/bitcheck.sh OLD_RANDPOL_BINARY (a build of an earlier commit)}
O=${OUT:-runs/bitcheck}; rm -rf "$O"; mkdir -p "$O"
cols() { python3 - "$1" <<'PY'
import csv,sys
skip={'time_elapsed','Perf/collection_time','Perf/learning_time','Perf/returns_time','Perf/total_fps'}
r=list(csv.reader(open(sys.argv[1])))
h=r[0]; keep=[i for i,c in enumerate(h) if c not in skip]
for row in r[:4]: print(','.join(row[i] if i<len(row) else '' for i in keep))
PY
}
for pair in go2-randpol-flat:go2-flat-randpol-lambda1 go2-randpol-flat-mlp-critic:go2-flat-randpol-mlp-critic go2-ppo-flat:go2-flat-ppo; do
  old=${pair%%:*}; new=${pair##*:}
  $OLD train --preset $old --out $O/old-$old --set runner.max_iterations=3 >/dev/null 2>&1
  $NEW train --preset $new --out $O/new-$new --set runner.max_iterations=3 >/dev/null 2>&1
  if diff <(cols $O/old-$old/metrics.csv) <(cols $O/new-$new/metrics.csv) >/dev/null; then r=identical; else r=DIFFERENT; fi
  echo "$old (frozen binary) vs $new (HEAD), 1024 envs, seed 1, iterations 1-3: $r"
done
$NEW train --preset go2-flat-randpol-reference --set model.init_std=0.5 --out $O/new-ref-s1 --set runner.max_iterations=3 >/dev/null 2>&1
if diff <(cols docs/results/reference/seed1/metrics.csv) <(cols $O/new-ref-s1/metrics.csv) >/dev/null; then r=identical; else r=DIFFERENT; fi
echo "docs/results/reference/seed1 (committed, session 6) vs go2-flat-randpol-reference init_std 0.5 (HEAD), iterations 1-3: $r"
