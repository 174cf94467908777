#!/usr/bin/env bash
# Issue 22: which heading input? The shipped recipe (one hidden layer of 30 sigmoid units, dropout
# 0.2 on it, 600 epochs, seed 0, data/jackal_sim.csv) trained with each kinematics map
# (model/kinematics_map.hpp), then measured on the same grid and in closed loop:
#   raw_theta  (x, y, theta, v, omega) -> world rates     configs/zoo/raw_theta.json (before issue 22)
#   sincos     (x, y, sin, cos, v, omega) -> world rates  configs/train_sincos.json
#   body       (v, omega) -> body-frame rates             configs/train.json (the shipped model)
# Closed loop: configs/goal_set.json (16 goals) x seeds SEEDS (default 0-4), neural and Dropout
# MPC with converged box_ddp members, 15 s per goal, as the study runs them; then the shipped
# model alone over seeds TARGET_SEEDS (default 0-19) with the oracle (issue 22's success target).
#   results/heading_inputs/report.md  (committed; the script states its date, commit and run time)
# OUT=DIR for a quick look that keeps the committed report; GOAL_SET (default configs/goal_set.json)
# and EPOCHS (the recipes' epochs) narrow it.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/heading_inputs}
rm -rf "$out/runs" "$out/models" "$out/targets"
mkdir -p "$out/runs" "$out/models"
start=$(date +%s)
jackal_sim
for m in raw_theta:configs/zoo/raw_theta.json sincos:configs/train_sincos.json body:configs/train.json; do
  $exe train --data "$sim" --config "${m#*:}" ${EPOCHS:+--epochs "$EPOCHS"} --out "$out/models/${m%%:*}.json" 2>&1 | tail -1
done
models="$out/models/raw_theta.json,$out/models/sincos.json,$out/models/body.json"
$exe sweep --config "$goal_set" --seeds "${SEEDS:-0-4}" --jobs 2 --set scenario.max_time=15 \
  --grid "model.weights=$models" --set mpc.solver.method=box_ddp \
  --set 'controllers=["neural_mpc","dropout_mpc"]' --out "$out/runs" > "$out/sweep.txt" 2>&1
# Issue 22's success target: the shipped model over the goal set x seeds TARGET_SEEDS (default
# 0-19), neural, Dropout and oracle MPC, the same settings.
$exe sweep --config "$goal_set" --seeds "${TARGET_SEEDS:-0-19}" --jobs 2 --set scenario.max_time=15 \
  --set mpc.solver.method=box_ddp \
  --set 'controllers=["neural_mpc","dropout_mpc","oracle_mpc"]' --out "$out/targets" > "$out/targets.txt" 2>&1
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 scripts/tool.py heading_inputs "$out" --elapsed "$elapsed" --seeds "${SEEDS:-0-4}" --target-seeds "${TARGET_SEEDS:-0-19}" --commit "$stamp_commit" > "$out/report.md"
cat "$out/report.md"
