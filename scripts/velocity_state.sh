#!/usr/bin/env bash
# Issue 37: does a velocity-state model earn its place on the Warthog? Leave one logging session
# out (data/robot_logs/warthog_grass.csv, `dataset --session-gap 150 --previous-rates`, 7
# sessions): for each held-out session and training seeds 0-4, train
#   kinematic  configs/train_warthog.json           (body-frame rates of (v, omega), 16 softplus; shipped)
#   velocity   configs/train_warthog_velocity.json  (the same with the body velocity state v_b, omega_b)
#   residual   configs/train_warthog_residual.json  (the same network on what the first-order lag line
#              misses, the line fitted on the training sessions and kept as its prior)
# on the other six, and score each with `evaluate` on the held-out session's rows that know their
# previous rates, beside the baselines fitted on the other six: the unicycle with slip and the
# first-order lag line.
#   results/real_robot/velocity_state/report.md  (committed; stamped with command, date, commit)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
py=/usr/bin/python3
report=${OUT:-results/real_robot/velocity_state}  # OUT=DIR: elsewhere (the tests)
out=$report/runs
rm -rf "$out"
mkdir -p "$out"
$exe dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --previous-rates --out "$out/dataset.csv" \
  > "$out/dataset.txt"
last=$($py -c "import csv,sys; print(max(int(r['session']) for r in csv.DictReader(open(sys.argv[1]))))" "$out/dataset.csv")
seeds=(0 1 2 3 4)
# One fold: model, seed, held-out session.
fold() {
  local model=$1 seed=$2 k=$3 base=configs/train_warthog.json name=$out/${1}_s${2}_k$3
  [ "$model" = velocity ] && base=configs/train_warthog_velocity.json
  [ "$model" = residual ] && base=configs/train_warthog_residual.json
  $py -c "import json,sys; c=json.load(open(sys.argv[1])); c['seed']=int(sys.argv[2]); c['test_sessions']=[int(sys.argv[3])]; json.dump(c, open(sys.argv[4],'w'))" \
    "$base" "$seed" "$k" "$name.cfg.json"
  $exe train --data "$out/dataset.csv" --config "$name.cfg.json" --out "$name.json" > "$name.train.txt" 2>&1
  $exe evaluate --weights "$name.json" --data "$out/dataset.csv" --out "$name.eval.json" > /dev/null
}
export -f fold
export out exe py
for s in "${seeds[@]}"; do for k in $(seq 0 "$last"); do for m in kinematic velocity residual; do echo "$m $s $k"; done; done; done |
  xargs -P 2 -L 1 bash -c 'fold "$@"' _
{ stamp "scripts/velocity_state.sh"; echo; $py scripts/tool.py velocity_state "$out" "$last" "${seeds[*]}"; } \
  > "$report/report.md"
echo "velocity_state.sh: wrote $report/report.md"
