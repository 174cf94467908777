#!/usr/bin/env bash
# Issue 13: from a real robot's log to a closed loop, reproducibly.
#   scripts/real_robot.sh [warthog|husky]      (default warthog; SHIP=1 updates the shipped files)
# 1. dataset: segments at gaps (2.5 x the median step) and outliers, difference quotients; the
#    Warthog's 7 logging sessions labelled (a step longer than 150 s starts the next);
# 2. train: Warthog configs/train_warthog.json (body-frame rates of (v, omega); the last session held
#    out whole), Husky configs/train_husky.json (the same recipe; one session, so split by time);
# 3. evaluate: held-out MSE against the zero model and the unicycle with slip, both fitted on the
#    same training part;
# 4. fit-plant: the unicycle with slip and its noise, fitted to the settled rows of the whole log;
# 4b. the velocity-state model (configs/train_<robot>_velocity.json: (v, omega) and the previous
#    measured rates (v_b, omega_b)) on the dataset with --previous-rates, the same split, and its
#    evaluation beside the first-order lag line (its closed loops: scripts/robot_lag.sh);
# 5. both scenarios (configs/warthog_{parking,point_goal}.json with this model and plant), both
#    controllers, seeds 0-9; the table and seed 0's figures.
# Everything goes to results/real_robot/<robot>/. For the Warthog the script says whether the
# models and the plant equal the shipped data/warthog_mlp.json, data/warthog_velocity_mlp.json and
# configs/warthog_*.json.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
robot=${1:-warthog}
case "$robot" in
  warthog) log=data/robot_logs/warthog_grass.csv; train_cfg=configs/train_warthog.json; sess=(--session-gap 150) ;;
  husky) log=data/robot_logs/husky_wetgrass.csv; train_cfg=configs/train_husky.json; sess=() ;;
  *) echo "real_robot.sh: unknown robot '$robot' (warthog or husky)" >&2; exit 2 ;;
esac
build_tool
py=/usr/bin/python3
out=${OUT:-results/real_robot/$robot}  # OUT=DIR: elsewhere (the tests)
rm -rf "$out"
mkdir -p "$out"
$exe dataset --log "$log" "${sess[@]}" --out "$out/dataset.csv" 2>&1 | tee "$out/dataset.txt"
$exe train --data "$out/dataset.csv" --config "$train_cfg" --out "$out/mlp.json" 2>&1 | tail -1
$exe evaluate --weights "$out/mlp.json" --data "$out/dataset.csv" --out "$out/evaluate.json" | tee "$out/evaluate.txt"
$exe fit-plant --log "$log" --form slip --out "$out/plant.json" | tee "$out/fit_plant.txt"
$exe dataset --log "$log" "${sess[@]}" --previous-rates --out "$out/dataset_velocity.csv" > "$out/dataset_velocity.txt"
$exe train --data "$out/dataset_velocity.csv" --config "configs/train_${robot}_velocity.json" \
  --out "$out/mlp_velocity.json" 2>&1 | tail -1
$exe evaluate --weights "$out/mlp_velocity.json" --data "$out/dataset_velocity.csv" --out "$out/evaluate_velocity.json" \
  | tee "$out/evaluate_velocity.txt"
# The scenario configs with this robot's model and plant.
$py scripts/tool.py robot_configs "$out" "$robot"
$exe sweep --base "$out/parking.json" --base "$out/point_goal.json" --seeds 0-9 --jobs 2 --out "$out/runs" >/dev/null
{ stamp "scripts/real_robot.sh $robot"; echo; $py scripts/tool.py real_robot "$out"; } | tee "$out/tables.md"
for sc in parking point_goal; do
  run=$(ls -d "$out/runs/${robot}_$sc/"*seed=0)
  $py scripts/tool.py plot_run "$run" >/dev/null
  cp "$run/paths.png" "$out/${sc}_paths_seed0.png"
done
if [ "$robot" = warthog ]; then
  if [ "${SHIP:-0}" = 1 ]; then
    cp "$out/mlp.json" data/warthog_mlp.json
    cp "$out/mlp_velocity.json" data/warthog_velocity_mlp.json
    $py scripts/tool.py ship_plant "$out"
    echo "real_robot.sh: updated data/warthog_mlp.json, data/warthog_velocity_mlp.json and the plant of configs/warthog_*.json"
  fi
  cmp -s "$out/mlp.json" data/warthog_mlp.json && echo "real_robot.sh: the model equals data/warthog_mlp.json" \
    || echo "real_robot.sh: the model differs from data/warthog_mlp.json (SHIP=1 to update it)"
  cmp -s "$out/mlp_velocity.json" data/warthog_velocity_mlp.json \
    && echo "real_robot.sh: the velocity-state model equals data/warthog_velocity_mlp.json" \
    || echo "real_robot.sh: the velocity-state model differs from data/warthog_velocity_mlp.json (SHIP=1 to update it)"
fi
echo "real_robot.sh: results in $out (tables.md, evaluate.txt, fit_plant.txt, *_paths_seed0.png)"
