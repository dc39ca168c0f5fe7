#!/usr/bin/env bash
# Reproduces "The authors' recipe" in docs/results.md: RANDPOL as the paper's
# authors' code trains it (go2-flat-randpol-reference: the reference recipe
# at a 2-core scale on the flat task, 1024 envs x 50 steps), then an
# ablation that turns its choices off one at a time.
# 1. The recipe as it stands (initial std 1): three seeds of 220 iterations
#    (11.3M env steps), each evaluated; the seeds that had not walked by
#    then continued: seed 2 to 240 iterations (it walked at 227), seed 1
#    toward 590 (30.2M). The 40-iteration seed 1 of earlier versions stays.
# 2. The recipe with an initial std of 0.5, five seeds of 220 iterations
#    (11.3M env steps), each evaluated on the fixed command grid.
# 3. The ablation: 40 iterations (2.0M env steps) of the std-0.5 recipe with
#    one choice reverted to randpol's default per run; the base is the
#    first 40 iterations of step 2's seeds 1 and 2 (the runs are deterministic).
# 4. PPO on the same task and budget (go2-flat-ppo-reference: 1024 envs x
#    24 steps x 460 iterations = 11.3M env steps), initial std 0.5, seed 1,
#    evaluated.
# Rerunning skips finished runs.
set -euo pipefail
cd "$(dirname "$0")/.."
make build
B=./target/release/randpol
OUT=${OUT:-runs/reference}
P=go2-flat-randpol-reference
finished() { [ -f "$1/checkpoints/model_$(printf %06d "$2").safetensors" ]; }
finished "$OUT/as-is-s1" 40 ||
  $B train --preset $P --out "$OUT/as-is-s1" --set runner.max_iterations=40
$B sweep --preset $P --seeds 3 --out "$OUT/as-is"
for cont in 2:240 1:590; do
  seed=${cont%:*} its=${cont#*:}
  finished "$OUT/as-is/$P-s$seed" "$its" ||
    $B train --resume "$OUT/as-is/$P-s$seed" --set runner.max_iterations="$its"
done
$B sweep --preset $P --seeds 5 --out "$OUT/std05" --set model.init_std=0.5
ablate() {
  local name=$1; shift
  local args=()
  for kv in "$@"; do args+=(--set "$kv"); done
  finished "$OUT/ablation/$name" 40 ||
    $B train --preset $P --out "$OUT/ablation/$name" --set model.init_std=0.5 \
      --set runner.max_iterations=40 "${args[@]}"
}
ablate sgd-critic algorithm.critic_fit=sgd
ablate elu-features model.feature_output_activation=true
ablate fan-in-init model.feature_init_scale=1.0 model.feature_bias_init=uniform
ablate spec-curriculum task.commands.curriculum_rule=per_term task.commands.curriculum_step=0.1 \
  task.commands.missed_check=wait task.commands.standing_fraction=0.1
ablate lambda-1 algorithm.lam=1.0
ablate direct-std model.std_parametrization=direct
ablate staggered-starts runner.random_episode_length=true
finished "$OUT/ppo-std05-s1" 460 ||
  $B train --preset go2-flat-ppo-reference --out "$OUT/ppo-std05-s1" --set model.init_std=0.5
[ -f "$OUT/ppo-std05-s1/eval.json" ] || $B eval "$OUT/ppo-std05-s1"
# 5. The comparison's PPO: the same, with the curriculum check waiting for
#    an ending episode (task.commands.missed_check=wait), 5 seeds; then the
#    report over both sweeps.
$B sweep --preset go2-flat-ppo-reference --seeds 5 --out "$OUT/ppo-wait" \
  --set model.init_std=0.5 --set task.commands.missed_check=wait
$B report "$OUT"/std05/*-s[1-5] "$OUT"/ppo-wait/*-s[1-5] --out "$OUT/comparison"
