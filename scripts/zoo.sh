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
# on its own training data's test split, scale on configs/calibration_runs.json (seeds 100-104,
# MC dropout at the file's own p), so the study reports every uncertainty.model for every model.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
source "$(dirname "$0")/stamp.sh"
build_tool
mkdir -p data/zoo results/zoo
[ -f data/jackal_sim.csv ] || $exe generate-data --config configs/datagen.json --out data/jackal_sim.csv
awk -F, 'NR == 1 || $4 > 0' data/jackal_sim.csv > results/zoo/forward_only.csv  # column 4: v
train() { $exe train --data "$1" --config "$2" --out "data/zoo/$3.json" 2>&1 | tail -1; }
train data/jackal_sim.csv configs/train_paper.json paper
for f in 01 05 20; do train data/jackal_sim.csv "configs/zoo/scarce_$f.json" "scarce_$f"; done
train results/zoo/forward_only.csv configs/zoo/forward_only.json forward_only
train data/jackal_sim.csv configs/zoo/overtrained.json overtrained
train data/jackal_sim.csv configs/zoo/unbiased.json unbiased
train data/jackal_sim.csv configs/zoo/raw_theta.json raw_theta
calibrate() {  # name, training data
  local runs="results/zoo/calibration_runs/$1"
  rm -rf "$runs"  # the sweep would resume runs of the previous weights
  $exe sweep --config configs/calibration_runs.json --set "model.weights=data/zoo/$1.json" --set ensemble.dropout_p=null \
    --out "$runs" > /dev/null 2>&1
  $exe calibrate --config configs/calibration.json --weights "data/zoo/$1.json" --set ensemble.dropout_p=null --data "$2" \
    --runs "$runs"/calibration/*/ --out "data/zoo/$1.json" | tail -1
}
for m in paper scarce_01 scarce_05 scarce_20 overtrained unbiased raw_theta; do calibrate "$m" data/jackal_sim.csv; done
calibrate forward_only results/zoo/forward_only.csv
table=$(/usr/bin/python3 scripts/tool.py zoo data/jackal_mlp.json \
  data/zoo/{paper,scarce_01,scarce_05,scarce_20,forward_only,overtrained,unbiased,raw_theta}.json)
{ stamp scripts/zoo.sh; echo; echo "$table"; } | tee results/zoo/report.md
