#!/usr/bin/env bash
# Issue 37: a real robot's closed loops on the plant fitted from its log with the actuators' lag
# and delay (`fit-plant --lag --force`: time constants and delay beside the slip and noise; since
# issue 50 fit-plant calls this lag not identified on both shipped logs, and --force writes it
# anyway, saying so in fit_plant.txt), with its
# kinematic model (inputs v, omega) and its velocity-state model (v, omega, v_b, omega_b), both
# controllers, both scenarios, seeds 0-9 (as scripts/real_robot.sh), without and with the
# controllers compensating the delay (control.delay = the fitted delay).
#   scripts/robot_lag.sh [warthog|husky]   (default warthog)
#   warthog: the shipped data/warthog_mlp.json, data/warthog_velocity_mlp.json and
#            configs/warthog_{parking,point_goal}.json
#   husky:   results/real_robot/husky/ (mlp.json, mlp_velocity.json and the scenario configs;
#            scripts/real_robot.sh husky makes them, and is run here when they are missing)
#   results/real_robot/<robot>_lag/report.md  (committed; stamped with command, date, commit)
# OUT=DIR for a quick look that keeps the committed report; SEEDS (default 0-9) narrows it.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
robot=${1:-warthog}
case "$robot" in
  warthog) log=data/robot_logs/warthog_grass.csv; kin=data/warthog_mlp.json; vel=data/warthog_velocity_mlp.json
           configs=(configs/warthog_parking.json configs/warthog_point_goal.json) ;;
  husky) log=data/robot_logs/husky_wetgrass.csv; d=results/real_robot/husky; kin=$d/mlp.json; vel=$d/mlp_velocity.json
         configs=("$d/parking.json" "$d/point_goal.json") ;;
  *) echo "robot_lag.sh: unknown robot '$robot' (warthog or husky)" >&2; exit 2 ;;
esac
build_tool
[ -e "$vel" ] || EXE=$exe scripts/real_robot.sh "$robot" > /dev/null
py=/usr/bin/python3
report=${OUT:-results/real_robot/${robot}_lag}
out=$report/runs
rm -rf "$out"
mkdir -p "$out"
$exe fit-plant --log "$log" --lag --force --out "$out/plant.json" > "$out/fit_plant.txt"
tc=$($py -c "import json,sys; print(json.dumps(json.load(open(sys.argv[1]))['plant']['time_constant']))" "$out/plant.json")
delay=$($py -c "import json,sys; print(json.load(open(sys.argv[1]))['plant']['delay'])" "$out/plant.json")
bases=()
for c in "${configs[@]}"; do bases+=(--base "$c"); done
for cd in 0 "$delay"; do
  $exe sweep "${bases[@]}" --seeds "${SEEDS:-0-9}" --jobs 2 --grid "model.weights=$kin,$vel" \
    --set plant.delay="$delay" --set "plant.time_constant=$tc" --set control.delay="$cd" \
    --out "$out/control_delay_$cd" > /dev/null 2> "$out/sweep_$cd.log"
done
{ stamp "scripts/robot_lag.sh $robot"; echo; $py scripts/tool.py robot_lag "$out" "$delay" "$tc" "$robot" \
  "kinematic=$kin" "velocity-state=$vel"; } > "$report/report.md"
echo "robot_lag.sh: wrote $report/report.md"
