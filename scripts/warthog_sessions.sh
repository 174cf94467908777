#!/usr/bin/env bash
# Issue 22: does the Warthog model generalize to a logging session it has never seen?
# data/robot_logs/warthog_grass.csv split into its 7 sessions (a step longer than 150 s starts a
# new one: `dataset --session-gap 150`). Recipes, each trained with seeds 0-4:
#   body16   configs/train_warthog.json (shipped: body-frame rates of (v, omega), 16 softplus units)
#   relu16   the same with relu units (shipped from issue 22 to issue 47)
#   body128  the same with 128 relu units (shipped from issue 22 until the recipe choice below)
#   theta    configs/train_warthog_theta.json (the recipe before issue 22: theta, v, omega, 9 rotated copies)
# 1. Recipe choice, on sessions 0-5 only (the shipped model's training sessions; session 6 is not
#    read): leave one of sessions 0-5 out, train on the other five, relu16 against body128.
# 2. Leave one session out over all 7: train on six, evaluate on the seventh, every recipe,
#    against the unicycle with slip fitted on the same six sessions (`evaluate`).
# 3. Session 6, which the recipe choice never saw, inside and outside the training commands.
# 4. What is left to learn: the unicycle fitted on the held-out session itself, the five seeds'
#    average, an interval over which sessions were logged, and what a velocity state would add.
#   results/real_robot/warthog_sessions/report.md  (committed; stamped with command, date, commit)
# OUT=DIR for a quick look that keeps the committed report; SEEDS (default "0 1 2 3 4") and EPOCHS
# (every recipe's epochs) narrow it.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
py=/usr/bin/python3
report=${OUT:-results/real_robot/warthog_sessions}
out=$report/runs
rm -rf "$out"
mkdir -p "$out"
$exe dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --out "$out/dataset.csv" > "$out/dataset.txt" 2>&1
last=$($py -c "import csv,sys; print(max(int(r['session']) for r in csv.DictReader(open(sys.argv[1]))))" "$out/dataset.csv")
$py scripts/tool.py sessions_before "$out/dataset.csv" "$out/inner.csv" "$last"
read -r -a seeds <<< "${SEEDS:-0 1 2 3 4}"
# One fold: recipe, seed, held-out session, dataset tag (outer: all sessions; inner: 0..last-1).
fold() {
  local recipe=$1 seed=$2 k=$3 tag=$4 base over='{}'
  case $recipe in
    body16) base=configs/train_warthog.json ;;
    relu16) base=configs/train_warthog.json; over='{"activation": "relu"}' ;;
    body128) base=configs/train_warthog.json; over='{"hidden": [128], "activation": "relu"}' ;;
    theta) base=configs/train_warthog_theta.json ;;
  esac
  local data=$out/dataset.csv name=$out/${tag}_${recipe}_s${seed}_k$k
  [ "$tag" = inner ] && data=$out/inner.csv
  $py -c "import json,sys; c=json.load(open(sys.argv[1])); c.update(json.loads(sys.argv[2])); c['seed']=int(sys.argv[3]); c['test_sessions']=[int(sys.argv[4])]; json.dump(c, open(sys.argv[5],'w'))" \
    "$base" "$over" "$seed" "$k" "$name.cfg.json"
  $exe train --data "$data" --config "$name.cfg.json" ${EPOCHS:+--epochs "$EPOCHS"} --out "$name.json" > "$name.train.txt" 2>&1
  $exe evaluate --weights "$name.json" --data "$data" --out "$name.eval.json" > /dev/null
}
export -f fold
export out exe py EPOCHS
for s in "${seeds[@]}"; do
  for k in $(seq 0 "$last"); do for r in body16 relu16 body128 theta; do echo "$r $s $k outer"; done; done
  for k in $(seq 0 $((last - 1))); do for r in relu16 body128; do echo "$r $s $k inner"; done; done
done | xargs -P 2 -L 1 bash -c 'fold "$@"' _
# The shipped model (trained on sessions 0..last-1, the last held out) on every row.
$exe predict --weights data/warthog_mlp.json --input "$out/dataset.csv" --out "$out/shipped_pred.csv" > /dev/null
# Every outer body16 model on every row (section 4's average over the seeds).
for s in "${seeds[@]}"; do for k in $(seq 0 "$last"); do
  $exe predict --weights "$out/outer_body16_s${s}_k$k.json" --input "$out/dataset.csv" --out "$out/outer_body16_s${s}_k$k.pred.csv" > /dev/null
done; done
# The unicycle with slip fitted on each session itself (section 4: what a command-only line could
# reach): `evaluate` fits its baselines on the scored rows when the data are not the network's own
# (a network trained on inner.csv scored on dataset.csv).
for k in $(seq 0 "$last"); do
  $exe evaluate --weights "$out/inner_relu16_s0_k0.json" --data "$out/dataset.csv" --sessions "$k" \
    --out "$out/in_sample_k$k.eval.json" > /dev/null
done
{ stamp "scripts/warthog_sessions.sh"; echo; $py scripts/tool.py warthog_sessions "$out" "$last" "${seeds[*]}"
} | tee "$report/report.md"
