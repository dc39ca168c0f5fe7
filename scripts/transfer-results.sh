#!/usr/bin/env bash
# The runs behind docs/results/transfer/ (docs/results.md, "Transfer"):
# three seeds each of go2-flat-randpol-transfer and go2-flat-randpol-fast to
# the walking criterion, alternating so both see the same host load; seed 1
# of each on to its 470 iterations (the transfer one is
# assets/policies/go2-flat-randpol-transfer, the fast one make run's policy
# before it); each walked checkpoint evaluated with and without the actuator
# randomization; both final policies through sim2sim's robustness table.
# About 90 minutes on an idle 2-core machine. Rerunning skips finished steps.
set -euo pipefail
cd "$(dirname "$0")/.."
R=${RANDPOL:-./target/release/randpol}
O=${OUT:-runs/transfer}
mkdir -p "$O"
P=(go2-flat-randpol-transfer go2-flat-randpol-fast)
for s in 1 2 3; do
  for p in "${P[@]}"; do
    d=$O/$p-s$s
    [ -f "$d/walked.txt" ] && continue
    $R train --preset "$p" --seed "$s" --until-walking --out "$d" | tee "$d.log"
    grep -o "walking criterion met at iteration [0-9]*" "$d.log" | grep -o "[0-9]*$" > "$d/walked.txt"
  done
done
ON=(); OFF=()
for k in joint_damping joint_friction armature kp_scale kd_scale torque_limit action_latency; do
  ON+=(--set "task.randomization.$k=true"); OFF+=(--set "task.randomization.$k=false")
done
for s in 1 2 3; do
  for p in "${P[@]}"; do
    d=$O/$p-s$s
    ck=$d/checkpoints/$(printf "model_%06d.safetensors" "$(cat "$d/walked.txt")")
    $R eval "$ck" --set task.joint_frictionloss=0.2 "${OFF[@]}" --out "$d/eval-nominal.json"
    $R eval "$ck" --set task.joint_frictionloss=0.2 "${ON[@]}" --out "$d/eval-randomized.json"
  done
done
for p in "${P[@]}"; do
  $R train --resume "$O/$p-s1"
  $R eval "$O/$p-s1"
  $R export "$O/$p-s1" --out "$O/export-$p/exported"
  $R sim2sim "$O/export-$p" --out "$O/sim2sim-$p"
done
