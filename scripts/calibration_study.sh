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
# OUT=DIR: a quick look that writes a calibrated copy of the shipped model and the tables under DIR
# (nothing shipped changes); SEEDS (default 0-19), CAL_SEEDS (100-104) and FRESH_SEEDS (105-109).
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/calibration}
rm -rf "$out"  # sweeps resume finished jobs; these must be redone with the file calibrate writes
mkdir -p "$out"
weights=data/jackal_mlp.json w=()  # w: the configs' own model.weights, data/jackal_mlp.json; with OUT, a copy
[ -z "${OUT:-}" ] || { cp "$weights" "$out/"; weights=$out/jackal_mlp.json; w=(--set "model.weights=$weights"); }
jackal_sim
$exe sweep --config configs/calibration_runs.json "${w[@]}" ${CAL_SEEDS:+--seeds "$CAL_SEEDS"} \
  --out "$out/calibration_runs" >/dev/null
$exe calibrate --config configs/calibration.json --weights "$weights" --data "$sim" \
  --runs "$out"/calibration_runs/calibration/*/ --out "$weights" | tee "$out/calibrate.txt"
$exe sweep --base configs/parking.json --base configs/point_goal.json --seeds "${SEEDS:-0-19}" --jobs 2 "${w[@]}" \
  --grid uncertainty.model=epistemic,predictive,calibrated --out "$out/evaluation" >/dev/null
/usr/bin/python3 scripts/tool.py calibration "$out/evaluation" > "$out/evaluation.md"
# 6. The calibration runs' own goals with seeds 105-109, which no fit used: steps exchangeable with
#    the calibration steps, the case the conformal guarantee covers (issue 22).
$exe sweep --config configs/calibration_runs.json --seeds "${FRESH_SEEDS:-105-109}" "${w[@]}" \
  --out "$out/exchangeable" >/dev/null
{
  stamp scripts/calibration_study.sh
  echo
  cat "$out/evaluation.md"
  echo
  echo "## The calibration goals with fresh seeds (${FRESH_SEEDS:-105-109}): exchangeable with the calibration steps"
  echo
  /usr/bin/python3 scripts/tool.py calibration "$out/exchangeable"
} | tee "$out/tables.md"
for model in epistemic predictive calibrated; do
  /usr/bin/python3 scripts/tool.py plot_calibration --out "$out/reliability_$model.png" \
    --title "uncertainty.model = $model, seeds ${SEEDS:-0-19}, both scenarios" \
    "$out"/evaluation/*/"uncertainty.model=${model}_"*/
done
echo "calibration_study: tables in $out/tables.md, figures $out/reliability_*.png"
