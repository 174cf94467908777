#!/usr/bin/env bash
# Issue 37's calibration target: the conformal intervals of the velocity-state model on the lagged
# Jackal (tau = 0.1 s on v, 1.0 s on omega), on runs not used to calibrate. Needs the models of
# scripts/study_lag.sh (results/study_lag/runs/tau_1.0/models). As scripts/calibration_study.sh:
# calibration runs (configs/calibration_runs.json: 10 goals x seeds 100-104) on the lagged plant;
# `calibrate` fits the residual on the model's held-out rows and the scale and conformal multiples
# on those runs; then parking and point_goal x seeds 0-19 with uncertainty.model = calibrated.
#   results/study_lag/calibration.md  (committed; stamped with command, date, commit)
# OUT=DIR: the study's directory (scripts/study_lag.sh's OUT) to read the models from and write
# into; SEEDS (default 0-19) and CAL_SEEDS (default the runs config's) for a quick look.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
dir=${OUT:-results/study_lag}
models=$dir/runs/tau_1.0/models
[ -f "$models/velocity.json" ] || { echo "calibration_lag.sh: $models/velocity.json: run scripts/study_lag.sh first" >&2; exit 2; }
out=$dir/calibration_runs
rm -rf "$out"
mkdir -p "$out"
lag=(--set 'plant.time_constant=[0.1,1.0]')
cp "$models/velocity.json" "$out/velocity.json"
$exe sweep --config configs/calibration_runs.json --set "model.weights=$out/velocity.json" "${lag[@]}" \
  ${CAL_SEEDS:+--seeds "$CAL_SEEDS"} --out "$out/calibration_runs" > /dev/null
$exe calibrate --config configs/calibration.json --set "model.weights=$out/velocity.json" "${lag[@]}" \
  --data "$models/data.csv" --runs "$out"/calibration_runs/calibration/*/ --out "$out/velocity_calibrated.json" \
  > "$out/calibrate.txt"
$exe sweep --base configs/parking.json --base configs/point_goal.json --seeds "${SEEDS:-0-19}" --jobs 2 \
  --set "model.weights=$out/velocity_calibrated.json" "${lag[@]}" --set uncertainty.model=calibrated \
  --out "$out/evaluation" > /dev/null
{
  stamp scripts/calibration_lag.sh
  echo
  echo "The velocity-state network of the 1.0 s lag ($models/velocity.json), calibrated"
  echo "as scripts/calibration_study.sh calibrates the shipped model, on the lagged plant; evaluated on parking and"
  echo "point_goal x seeds ${SEEDS:-0-19}, runs not used to calibrate. \`calibrate\` said:"
  echo
  sed 's/^/    /' "$out/calibrate.txt"
  echo
  /usr/bin/python3 scripts/tool.py calibration "$out/evaluation"
} > "$dir/calibration.md"
echo "calibration_lag.sh: wrote $dir/calibration.md"
