#!/usr/bin/env bash
# Issue 47: are the shipped configs' member solves converged, and what does the model change?
# Each shipped run config (CONFIGS, default: the Jackal, paper and Warthog configs and
# configs/obstacles/*.json) and configs/own_robot.json on the walk-through's model and plant
# (docs/robot_logs.md: the Warthog log's session 6, configs/train_own.json, fit-plant), seeds
# SEEDS (default 0-2), each with its own controllers; the two Warthog configs (since issue 50 on the
# velocity-state model) also with the kinematic data/warthog_mlp.json (softplus), and with that
# model retrained by its recipe with relu units, as shipped before issue 47, and with tanh
# (MODELS=0: not). Every run
# audited (`audit --every EVERY`, default 5, `--restarts 0`). Per config, model and controller:
# the share of converged solves (pooled over the seeds, and the seeds' range), the solver and
# its budget, the audit's median and p95 gap; Dropout MPC's step median on warthog_point_goal
# (each model) over point_goal's, seed by seed over STEP_SEEDS (default 0-9; runs of their own,
# not audited, so that no audit runs beside them), in this one script.
#   results/convergence/report.md  (committed; the script states its date, commit and run time)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/convergence}  # OUT=DIR: elsewhere (the tests)
rm -rf "$out/runs" "$out/step_runs" "$out/models"
mkdir -p "$out/runs" "$out/models"
configs=${CONFIGS:-"parking point_goal paper_parking paper_point_goal warthog_parking warthog_point_goal $(cd configs && echo obstacles/*.json | sed 's/\.json//g')"}
log=data/robot_logs/warthog_grass.csv
m=$out/models
# The walk-through's log (session 6 alone), model and plant; the Warthog recipe with smooth units.
{ head -1 "$log"; sed -n '2823,4454p' "$log"; } > "$m/own_log.csv"
$exe dataset --log "$m/own_log.csv" --out "$m/own.csv" > /dev/null
$exe train --data "$m/own.csv" --config configs/train_own.json --out "$m/own.json" > /dev/null 2>&1
$exe fit-plant --log "$m/own_log.csv" --out "$m/own_plant.json" > /dev/null
variants=()
if [ "${MODELS:-1}" = 1 ]; then
  cp data/warthog_mlp.json "$m/warthog_kinematic.json"  # shipped as the Warthog configs' model until issue 50
  variants+=(kinematic)
  $exe dataset --log "$log" --session-gap 150 --out "$m/warthog.csv" > /dev/null
  for act in relu tanh; do
    sed "s/\"softplus\"/\"$act\"/" configs/train_warthog.json > "$m/train_$act.json"
    $exe train --data "$m/warthog.csv" --config "$m/train_$act.json" --out "$m/warthog_$act.json" > /dev/null 2>&1
    variants+=("$act")
  done
fi
run() {  # run NAME SEED ARGS...: one run into runs/NAME/seed=SEED, audited
  local dir=$out/runs/$1/seed=$2
  mkdir -p "$(dirname "$dir")"
  $exe run --seed "$2" --out "$dir" "${@:3}" > /dev/null 2>&1
  $exe audit "$dir" --every "${EVERY:-5}" --restarts 0 --threads 2 > /dev/null
}
for s in $(seed_list "${SEEDS:-0-2}"); do
  for c in $configs; do
    run "$c" "$s" --config "configs/$c.json"
    case $c in warthog_*) for v in "${variants[@]}"; do run "$c@$v" "$s" --config "configs/$c.json" --weights "$m/warthog_$v.json"; done ;; esac
  done
  run own_robot "$s" --config configs/own_robot.json --weights "$m/own.json" --plant "$m/own_plant.json"
done
for s in $(seed_list "${STEP_SEEDS:-0-9}"); do
  d=$out/step_runs
  $exe run --seed "$s" --config configs/point_goal.json --out "$d/point_goal/seed=$s" > /dev/null 2>&1
  $exe run --seed "$s" --config configs/warthog_point_goal.json --out "$d/warthog_point_goal/seed=$s" > /dev/null 2>&1
  for v in "${variants[@]}"; do
    $exe run --seed "$s" --config configs/warthog_point_goal.json --weights "$m/warthog_$v.json" \
      --out "$d/warthog_point_goal@$v/seed=$s" > /dev/null 2>&1
  done
done
/usr/bin/python3 scripts/tool.py convergence "$out" "$(stamp "scripts/convergence.sh")" | tee "$out/report.md"
