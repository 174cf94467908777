#!/usr/bin/env bash
# Issue 37's speed target: the Dropout MPC step over the velocity-state layout (x, y, theta, v_b,
# omega_b) against the kinematic one (x, y, theta), interleaved run by run so that both see the
# same machine. Two Warthog networks of the same size (16 softplus units, body frame), trained on the
# whole log (`dataset --session-gap 150 --previous-rates`, the last session held out):
#   kinematic  configs/train_warthog.json           inputs (v, omega): 3 states
#   velocity   configs/train_warthog_velocity.json  inputs (v, omega, v_b, omega_b): 5 states
# For ROUNDS rounds (default 2) of seeds 0-9: configs/warthog_point_goal.json with dropout_mpc
# alone, kinematic then velocity. Reports each run's step median, the solver's objective
# evaluations per step and the wall time per evaluation, and the paired ratios.
#   scripts/layout_step_time.sh [ROUNDS]
#   results/real_robot/velocity_state/step_time.md  (committed; stamped with command, date, commit)
# OUT=DIR for a quick look that keeps the committed report; SEEDS (default 0-9) and EPOCHS narrow it.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
rounds=${1:-2}
report=${OUT:-results/real_robot/velocity_state}
out=$report/step_time_runs
rm -rf "$out"
mkdir -p "$out"
$exe dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --previous-rates --out "$out/dataset.csv" \
  > /dev/null
$exe train --data "$out/dataset.csv" --config configs/train_warthog.json ${EPOCHS:+--epochs "$EPOCHS"} --out "$out/kinematic.json" > /dev/null 2>&1
$exe train --data "$out/dataset.csv" --config configs/train_warthog_velocity.json ${EPOCHS:+--epochs "$EPOCHS"} --out "$out/velocity.json" \
  > /dev/null 2>&1
seeds=${SEEDS:-0-9}
for round in $(seq 1 "$rounds"); do
  for seed in $(seed_list "$seeds"); do
    for model in kinematic velocity; do
      $exe run --config configs/warthog_point_goal.json --weights "$out/$model.json" --seed "$seed" \
        --set 'controllers=["dropout_mpc"]' --out "$out/r${round}_s${seed}_$model" > /dev/null
    done
  done
done
{ stamp "scripts/layout_step_time.sh $rounds"; echo; /usr/bin/python3 scripts/tool.py layout_step_time "$out" "$rounds"; } \
  > "$report/step_time.md"
echo "layout_step_time.sh: wrote $report/step_time.md"
