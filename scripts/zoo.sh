#!/usr/bin/env bash
# Issue 14's model zoo: every model trained by the shipped trainer from the shipped data, with
# its metadata, into data/zoo/, and the stamped table results/zoo/report.md (scripts/tool.py zoo).
#   shipped        data/jackal_mlp.json itself (configs/train.json; not copied): body-frame rates of (v, omega)
#   raw_theta      configs/zoo/raw_theta.json: the shipped recipe before issue 22, world-frame rates
#                  of (x, y, theta, v, omega) with the raw heading (discontinuous at +-pi)
#   paper          configs/train_paper.json: dropout 0.2 on the inputs and the hidden layer
#   scarce_01/05/20 configs/zoo/scarce_*.json: 1 %, 5 %, 20 % of the rows (seeded subset)
#   forward_only   configs/zoo/forward_only.json on the rows with v > 0 only
#   overtrained    configs/zoo/overtrained.json: 1 % of the rows, 60,000 epochs
#   unbiased       configs/zoo/unbiased.json: 100 hidden units, dropout 0.1 on them
# All but raw_theta are body-frame models of (v, omega) (model/kinematics_map.hpp).
# Each zoo model is then calibrated as the shipped one is (scripts/calibration_study.sh): residual
# on the rows of its own training data it did not train on, scale on configs/calibration_runs.json (seeds 100-104,
# MC dropout at the file's own p), so the study reports every uncertainty.model for every model.
# OUT=DIR: a quick look that writes the models and the table under DIR (nothing shipped changes);
# EPOCHS (every model's epochs) and CAL_SEEDS (the calibration runs' seeds) narrow it.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
zoo=data/zoo out=results/zoo
[ -z "${OUT:-}" ] || { zoo=$OUT/zoo; out=$OUT; }
mkdir -p "$zoo" "$out"
jackal_sim
awk -F, 'NR == 1 || $4 > 0' "$sim" > "$out/forward_only.csv"  # column 4: v
train() { $exe train --data "$1" --config "$2" ${EPOCHS:+--epochs "$EPOCHS"} --out "$zoo/$3.json" 2>&1 | tail -1; }
train "$sim" configs/train_paper.json paper
for f in 01 05 20; do train "$sim" "configs/zoo/scarce_$f.json" "scarce_$f"; done
train "$out/forward_only.csv" configs/zoo/forward_only.json forward_only
train "$sim" configs/zoo/overtrained.json overtrained
train "$sim" configs/zoo/unbiased.json unbiased
train "$sim" configs/zoo/raw_theta.json raw_theta
calibrate() {  # name, training data
  local runs="$out/calibration_runs/$1"
  rm -rf "$runs"  # the sweep would resume runs of the previous weights
  $exe sweep --config configs/calibration_runs.json --set "model.weights=$zoo/$1.json" --set ensemble.dropout_p=null \
    ${CAL_SEEDS:+--seeds "$CAL_SEEDS"} --out "$runs" > /dev/null 2>&1
  $exe calibrate --config configs/calibration.json --weights "$zoo/$1.json" --set ensemble.dropout_p=null --data "$2" \
    --runs "$runs"/calibration/*/ --out "$zoo/$1.json" | tail -1
}
for m in paper scarce_01 scarce_05 scarce_20 overtrained unbiased raw_theta; do calibrate "$m" "$sim"; done
calibrate forward_only "$out/forward_only.csv"
table=$(/usr/bin/python3 scripts/tool.py zoo data/jackal_mlp.json \
  "$zoo"/{paper,scarce_01,scarce_05,scarce_20,forward_only,overtrained,unbiased,raw_theta}.json)
{ stamp scripts/zoo.sh; echo; echo "$table"; } | tee "$out/report.md"
