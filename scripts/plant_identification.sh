#!/usr/bin/env bash
# Issue 50: what fit-plant can stand behind on the shipped logs. fit-plant (intervals: segment
# bootstrap; replay on held-out segments; the plant it writes) on the whole Warthog and Husky logs,
# on every Warthog session alone, and on contiguous pieces of the Warthog log of 30 s, 1, 2 and 5 min of driving
# (3 pieces each, evenly spaced): which parameters are identified, and how the intervals
# and replay errors shrink with the length of log.
#   scripts/plant_identification.sh   ->  results/plant_identification/report.md (committed; stamped)
#                                          and replay_warthog.png (the whole Warthog log's held-out replays)
# Then the oracle on every written plant, both Warthog goals, seeds ORACLE_SEEDS (default 0-9); and
# fit-plant's lag against evaluate's lag line on both logs.
# OUT=DIR for a quick look that keeps the committed report; LENGTHS (default "30 60 120 300"; the log holds about 9.5 min of driving) and
# PIECES (default 3) narrow it.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/plant_identification}
rm -rf "$out/fits" "$out/logs"
mkdir -p "$out/fits" "$out/logs"
py=/usr/bin/python3
$py scripts/tool.py plant_identification split data/robot_logs/warthog_grass.csv "$out/logs" \
  "${LENGTHS:-30 60 120 300}" "${PIECES:-3}"
fit() {  # fit NAME LOG [ARGS]: fit-plant's fragment, report and printout (or its refusal) into fits/
  if ! $exe fit-plant --log "$2" --out "$out/fits/$1.plant.json" --report "$out/fits/$1.json" "${@:3}" \
      > "$out/fits/$1.txt" 2>&1; then
    echo "refused" >> "$out/fits/$1.txt"
  fi
}
fit whole_warthog data/robot_logs/warthog_grass.csv --replay "$out/fits/whole_warthog.replay.csv"
$py scripts/tool.py plot_replay "$out/fits/whole_warthog.replay.csv" "$out/replay_warthog.png" > /dev/null
fit whole_husky data/robot_logs/husky_wetgrass.csv
for f in "$out"/logs/*.csv; do fit "$(basename "$f" .csv)" "$f"; done
# The oracle (which knows the written plant exactly) on each written plant, both Warthog goals.
rm -rf "$out/oracle"
for p in "$out"/fits/*.plant.json; do
  name=$(basename "$p" .plant.json)
  for sc in warthog_parking warthog_point_goal; do
    for s in $(seed_list "${ORACLE_SEEDS:-0-9}"); do
      $exe run --config "configs/$sc.json" --plant "$p" --set 'controllers=["oracle_mpc"]' --seed "$s" \
        --out "$out/oracle/$name/$sc/seed=$s" > /dev/null 2>&1
    done
  done
done
# fit-plant's lag (rollouts of 3 s and of one log step) against evaluate's lag line (fitted on the
# training split of a velocity-state model's dataset, the robot's shipped recipe) on both logs.
rm -rf "$out/lag"
mkdir -p "$out/lag"
for robot in warthog husky; do
  case $robot in
    warthog) log=data/robot_logs/warthog_grass.csv; sess=(--session-gap 150) ;;
    husky) log=data/robot_logs/husky_wetgrass.csv; sess=() ;;
  esac
  for h in 3 0.1; do
    $exe fit-plant --log "$log" --lag-horizon "$h" --report "$out/lag/$robot.h$h.json" \
      --out "$out/lag/$robot.h$h.plant.json" > "$out/lag/$robot.h$h.txt" 2>&1
  done
  $exe dataset --log "$log" "${sess[@]}" --previous-rates --out "$out/lag/$robot.d.csv" > /dev/null
  $exe train --data "$out/lag/$robot.d.csv" --config "configs/train_${robot}_velocity.json" \
    --out "$out/lag/$robot.w.json" > /dev/null 2>&1
  $exe evaluate --weights "$out/lag/$robot.w.json" --data "$out/lag/$robot.d.csv" --out "$out/lag/$robot.ev.json" \
    > "$out/lag/$robot.ev.txt"
done
$py scripts/tool.py plant_identification report "$out" "$(stamp "scripts/plant_identification.sh")" | tee "$out/report.md"
