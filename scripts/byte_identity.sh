#!/usr/bin/env bash
# Checks that two dropout_mpc executables write the same run directories: both scenarios, both
# solvers, every controller, with and without obstacles, on a lagged plant with a compensated
# delay, a small sweep, the audit of three runs, a calibration, and the learning pipeline on a
# shipped robot log (dataset, train, evaluate, fit-plant). JSON files are compared
# with their timing fields (step_time_ms, real_time_factor) removed; every other file byte for byte.
#   scripts/byte_identity.sh BASE_EXE NEW_EXE [OUT_DIR]
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: scripts/byte_identity.sh BASE_EXE NEW_EXE [OUT_DIR]" >&2; exit 2; }
base=$1 new=$2 out=${3:-$(mktemp -d)}
rm -rf "$out/base" "$out/new" "$out/run"
all='controllers=["neural_mpc","dropout_mpc","oracle_mpc","cautious_dropout_mpc","scenario_mpc"]'
cases=(
  "parking|configs/parking.json|mpc.solver.method=box_ddp"
  "parking_slsqp|configs/parking.json|mpc.solver.method=slsqp"
  "point_goal|configs/point_goal.json|mpc.solver.method=box_ddp"
  "point_goal_slsqp|configs/point_goal.json|mpc.solver.method=slsqp"
  "cars|configs/obstacles/parking_between_cars.json|mpc.solver.method=box_ddp"
  "pillar_slsqp|configs/obstacles/corridor_pillar.json|mpc.solver.method=slsqp"
  "parking_full_network|configs/parking.json|ensemble.warm_start=full_network"
  "point_goal_own|configs/point_goal.json|ensemble.warm_start=own"
  "point_goal_delay|configs/point_goal.json|plant.delay=0.2;plant.time_constant=[0.1,0.3];control.delay=0.2"
)
# Each executable writes into the same path (it appears in config.json), then it is moved aside.
for who in base new; do
  exe=$base; [ $who = new ] && exe=$new
  mkdir -p "$out/run"
  for c in "${cases[@]}"; do
    IFS='|' read -r name cfg set <<<"$c"
    sets=()
    IFS=';' read -ra parts <<<"$set"
    for s in "${parts[@]}"; do sets+=(--set "$s"); done
    "$exe" run --config "$cfg" "${sets[@]}" --set "$all" --set scenario.max_time=6 \
      --set output.horizons=[0,5] --out "$out/run/$name" --force > "$out/run/$name.stdout" 2>&1 ||
      echo "byte_identity: $who $name exited $?" >&2
  done
  "$exe" sweep --base configs/point_goal.json --grid ensemble.M=1,3 --seeds 0-1 --set scenario.max_time=3 \
    --jobs 2 --out "$out/run/sweep" > "$out/run/sweep.stdout" 2>&1 || echo "byte_identity: $who sweep exited $?" >&2
  # The audit of a box_ddp run and of a blocked SLSQP run, and a calibration from two runs.
  for name in parking parking_slsqp cars; do
    "$exe" audit "$out/run/$name" --every 10 --restarts 1 --threads 2 > "$out/run/$name.audit.stdout" 2>&1 ||
      echo "byte_identity: $who audit $name exited $?" >&2
  done
  "$exe" calibrate --config configs/parking.json --runs "$out/run/parking" --runs "$out/run/point_goal" --min-rows 10 \
    --out "$out/run/calibrated.json" > "$out/run/calibrate.stdout" 2>&1 || echo "byte_identity: $who calibrate exited $?" >&2
  # The learning pipeline: a dataset from a shipped robot log, a short training, its evaluation
  # and the plant fitted to the log.
  "$exe" dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --out "$out/run/warthog.csv" \
    > "$out/run/dataset.stdout" 2>&1 || echo "byte_identity: $who dataset exited $?" >&2
  "$exe" train --data "$out/run/warthog.csv" --config configs/train_warthog.json --epochs 3 --out "$out/run/w.json" \
    > "$out/run/train.stdout" 2>/dev/null || echo "byte_identity: $who train exited $?" >&2
  "$exe" evaluate --weights "$out/run/w.json" --data "$out/run/warthog.csv" --out "$out/run/evaluate.json" \
    > "$out/run/evaluate.stdout" 2>&1 || echo "byte_identity: $who evaluate exited $?" >&2
  "$exe" fit-plant --log data/robot_logs/warthog_grass.csv --out "$out/run/plant.json" \
    > "$out/run/fit_plant.stdout" 2>&1 || echo "byte_identity: $who fit-plant exited $?" >&2
  mv "$out/run" "$out/$who"
done
/usr/bin/python3 scripts/tool.py compare_trees "$out/base" "$out/new" "byte_identity"
