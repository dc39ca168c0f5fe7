#!/usr/bin/env bash
# Reproduces docs/results.md: on the flat Go2 task, three seeds each, at a
# scale that fits a 2-core machine (512 envs):
# - RANDPOL with the recipe pinned from the paper's text (random-feature
#   critic stepped by Adam; go2-flat-randpol-spec-text): 200 iterations x
#   50 steps = 5.1M env steps;
# - RANDPOL's actor under a trained MLP critic (the go2-flat-randpol-mlp-critic
#   preset):
#   400 iterations x 24 steps = 4.9M env steps;
# - PPO (the go2-flat-ppo preset): 400 iterations x 24 steps = 4.9M env steps.
# Each seed is evaluated on the fixed command grid (`randpol eval`), then one
# report covers all nine runs. Rerunning skips finished seeds and resumes an
# interrupted one.
set -euo pipefail
cd "$(dirname "$0")/.."
make build
B=./target/release/randpol
OUT=${OUT:-runs/results}
SEEDS=${SEEDS:-3}
$B sweep --preset go2-flat-randpol-spec-text --seeds "$SEEDS" --out "$OUT/randpol" \
  --set task.num_envs=512 --set runner.max_iterations=200
$B sweep --preset go2-flat-randpol-mlp-critic --seeds "$SEEDS" --out "$OUT/randpol-mlp-critic" \
  --set task.num_envs=512 --set runner.max_iterations=400
$B sweep --preset go2-flat-ppo --seeds "$SEEDS" --out "$OUT/ppo" \
  --set task.num_envs=512 --set runner.max_iterations=400
$B report "$OUT"/randpol/go2-flat-randpol-spec-text-s* "$OUT"/randpol-mlp-critic/go2-flat-randpol-mlp-critic-s* \
  "$OUT"/ppo/go2-flat-ppo-s* --out "${REPORT:-docs/results}"
