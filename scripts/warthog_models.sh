#!/usr/bin/env bash
# Issue 50: which model and plant the shipped Warthog configs run, and why. Three measurements:
# prediction on unseen sessions (scripts/velocity_state.sh, rerun into OUT/velocity_state), the
# plant that replays best (fit-plant's report on the whole log), and the closed loops of both
# Warthog models on that plant (both shipped configs as they are, model.weights swept, seeds
# SEEDS, default 0-9).
#   scripts/warthog_models.sh   ->  results/real_robot/warthog_models/report.md (committed; stamped)
# OUT=DIR for a quick look that keeps the committed report.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
py=/usr/bin/python3
report=${OUT:-results/real_robot/warthog_models}
out=$report/runs
rm -rf "$out"
mkdir -p "$out"
OUT=$out/velocity_state EXE=$exe scripts/velocity_state.sh > /dev/null
$exe fit-plant --log data/robot_logs/warthog_grass.csv --report "$out/fit_plant.json" --out "$out/plant.json" \
  > "$out/fit_plant.txt"
$exe sweep --base configs/warthog_parking.json --base configs/warthog_point_goal.json --seeds "${SEEDS:-0-9}" --jobs 2 \
  --grid "model.weights=data/warthog_mlp.json,data/warthog_velocity_mlp.json" --out "$out/closed_loop" \
  > /dev/null 2> "$out/sweep.log"
$py scripts/tool.py warthog_models "$out" "$(stamp "scripts/warthog_models.sh")" > "$report/report.md"
echo "warthog_models.sh: wrote $report/report.md"
