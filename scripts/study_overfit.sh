#!/usr/bin/env bash
# Issue 14: does the ensemble help? Every model of the zoo x the goal set x 20 paired noise seeds,
# neural MPC against Dropout MPC at lambda 0.7 and 0.5, with the oracle as reference, member NLPs
# converged (box_ddp); then the headline models again with the budgeted SLSQP default, and three
# models (shipped, paper, overtrained) again with box_ddp's feedback warm start.
#   results/study_overfit/{report.md, summary.csv, success.png, paired.png, per_goal.png}  (committed)
#   results/study_overfit/runs/   the sweeps' run directories (about 1 GB; not committed)
# About 21 min on the 2-core machine (the report states the measured time).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null
scripts/build.sh >/dev/null
exe=./build/dropout_mpc
out=results/study_overfit
runs=$out/runs
rm -rf "$runs"  # sweeps resume finished jobs; a changed model must be rerun
mkdir -p "$runs"
start=$(date +%s)
models=data/jackal_mlp.json
for m in paper scarce_01 scarce_05 scarce_20 forward_only overtrained unbiased; do models+=",data/zoo/$m.json"; done
# Every run: the goal set's goals and seeds 0-19 (SEEDS=0-1 for a quick look), 15 s per goal, MC dropout
# at the file's own p.
common=(--config configs/goal_set.json --seeds "${SEEDS:-0-19}" --jobs 2 --set scenario.max_time=15 --set ensemble.dropout_p=null)
converged=(--set mpc.solver.method=box_ddp)
sweep() {  # name, args...
  local name=$1
  shift
  echo "study_overfit: sweep $name" >&2
  $exe sweep "${common[@]}" "$@" --out "$runs/$name" > "$runs/$name.txt"
}
sweep lambda_0.7 --grid "model.weights=$models" "${converged[@]}" --set 'controllers=["neural_mpc","dropout_mpc"]'
sweep lambda_0.5 --grid "model.weights=$models" "${converged[@]}" --set 'controllers=["dropout_mpc"]' \
  --set ensemble.lambda=0.5
sweep oracle "${converged[@]}" --set 'controllers=["oracle_mpc"]'
sweep slsqp_budget --grid "model.weights=data/jackal_mlp.json,data/zoo/unbiased.json" \
  --set mpc.solver.method=slsqp --set 'controllers=["neural_mpc","dropout_mpc"]'
sweep feedback --grid "model.weights=data/jackal_mlp.json,data/zoo/paper.json,data/zoo/overtrained.json" \
  "${converged[@]}" --set ensemble.warm_start=feedback --set 'controllers=["neural_mpc","dropout_mpc"]'
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 scripts/study_report.py "$runs" "$out" --elapsed "$elapsed" > /dev/null
echo "study_overfit: $out/report.md, summary.csv and figures in $elapsed s"
