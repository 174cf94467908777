#!/usr/bin/env bash
# Issue 12: the shipped model's uncertainty calibration, fitted and evaluated on data kept apart.
#   1. the training data (regenerated bit for bit if missing) for the held-out residual;
#   2. calibration runs: configs/calibration_runs.json (10 goals that no evaluation uses, seeds 100-104);
#   3. `calibrate`: residual on the trainer's test split, scale on the calibration runs, written
#      into data/jackal_mlp.json (only its optional "calibration" field changes);
#   4. evaluation: both paper scenarios, seeds 0-19, every uncertainty.model (the closed loop does
#      not depend on it, so the three runs of a seed differ only in std_*);
#   5. tables (results/calibration/tables.md) and the reliability diagrams;
#   6. the same tables on the calibration goals with fresh seeds (the conformal intervals' own case).
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
source "$(dirname "$0")/stamp.sh"
build_tool
out=results/calibration
rm -rf "$out"  # sweeps resume finished jobs; these must be redone with the file calibrate writes
mkdir -p "$out"
if [ ! -f data/jackal_sim.csv ]; then
  $exe generate-data --config configs/datagen.json --out data/jackal_sim.csv
fi
$exe sweep --config configs/calibration_runs.json --out "$out/calibration_runs" >/dev/null
$exe calibrate --config configs/calibration.json --data data/jackal_sim.csv \
  --runs "$out"/calibration_runs/calibration/*/ --out data/jackal_mlp.json | tee "$out/calibrate.txt"
$exe sweep --base configs/parking.json --base configs/point_goal.json --seeds 0-19 --jobs 2 \
  --grid uncertainty.model=epistemic,predictive,calibrated --out "$out/evaluation" >/dev/null
/usr/bin/python3 scripts/tool.py calibration "$out/evaluation" > "$out/evaluation.md"
# 6. The calibration runs' own goals with seeds 105-109, which no fit used: steps exchangeable with
#    the calibration steps, the case the conformal guarantee covers (issue 22).
$exe sweep --config configs/calibration_runs.json --seeds 105-109 --out "$out/exchangeable" >/dev/null
{
  stamp scripts/calibration_study.sh
  echo
  cat "$out/evaluation.md"
  echo
  echo "## The calibration goals with fresh seeds (105-109): exchangeable with the calibration steps"
  echo
  /usr/bin/python3 scripts/tool.py calibration "$out/exchangeable"
} | tee "$out/tables.md"
for model in epistemic predictive calibrated; do
  /usr/bin/python3 scripts/tool.py plot_calibration --out "$out/reliability_$model.png" \
    --title "uncertainty.model = $model, seeds 0-19, both scenarios" \
    "$out"/evaluation/*/"uncertainty.model=${model}_"*/
done
echo "calibration_study: tables in $out/tables.md, figures $out/reliability_*.png"
