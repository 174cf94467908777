#!/usr/bin/env bash
# Issue 37: the Warthog's closed loops on the plant fitted from its log with the actuators' lag
# and delay (`fit-plant --lag`: time constants and a 0.4 s delay beside the slip and noise), the
# shipped kinematic model (data/warthog_mlp.json) and the shipped velocity-state model
# (data/warthog_velocity_mlp.json), both controllers, both scenarios, seeds 0-9 (as
# scripts/real_robot.sh), without and with the controllers compensating the delay (control.delay =
# the fitted delay).
#   results/real_robot/warthog_lag/report.md  (committed; stamped with command, date, commit)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
source "$(dirname "$0")/stamp.sh"
build_tool
py=/usr/bin/python3
report=results/real_robot/warthog_lag
out=$report/runs
rm -rf "$out"
mkdir -p "$out"
$exe fit-plant --log data/robot_logs/warthog_grass.csv --lag --out "$out/plant.json" > "$out/fit_plant.txt"
tc=$($py -c "import json,sys; print(json.dumps(json.load(open(sys.argv[1]))['plant']['time_constant']))" "$out/plant.json")
delay=$($py -c "import json,sys; print(json.load(open(sys.argv[1]))['plant']['delay'])" "$out/plant.json")
for cd in 0 "$delay"; do
  $exe sweep --base configs/warthog_parking.json --base configs/warthog_point_goal.json --seeds 0-9 --jobs 2 \
    --grid model.weights=data/warthog_mlp.json,data/warthog_velocity_mlp.json \
    --set plant.delay="$delay" --set "plant.time_constant=$tc" --set control.delay="$cd" \
    --out "$out/control_delay_$cd" > /dev/null 2> "$out/sweep_$cd.log"
done
{ stamp "scripts/warthog_lag.sh"; echo; $py scripts/warthog_lag_report.py "$out" "$delay" "$tc"; } > "$report/report.md"
echo "warthog_lag.sh: wrote $report/report.md"
