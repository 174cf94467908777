#!/usr/bin/env bash
# Issue 14: does the ensemble help? Every model of the zoo x the goal set x 20 paired noise seeds,
# neural MPC against Dropout MPC at lambda 0.7 and 0.5, with the oracle as reference, member NLPs
# converged (box_ddp, the default: feedback warm start); then the headline models again with
# budgeted SLSQP, three models (shipped, paper, overtrained) again with the members' own warm
# start (the default before issue 23), and neural MPC on the
# shipped model with converged SLSQP (which solver finds which minimum). The zoo includes raw_theta,
# the former shipped model with the raw heading input, to show what the wrap costs.
#   results/study_overfit/{report.md, summary.csv, success.png, paired.png, per_goal.png}  (committed)
#   results/study_overfit/runs/   the sweeps' run directories (about 1 GB; not committed)
# About 26 min on the 2-core machine (the report states the measured time).
#   scripts/study_overfit.sh                 every sweep on this machine (2 worker processes)
#   scripts/study_overfit.sh --slurm [-- SBATCH_OPTIONS...]
#                                            every sweep through scripts/slurm_sweep.sh --wait, CHUNK
#                                            (default 50) jobs per array task, at most MAX_RUNNING
#                                            tasks at once if set (docs/slurm.md)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
source scripts/study_common.sh
study_setup study_overfit "$@"  # OUT=DIR: elsewhere (a quick look with SEEDS=0-1 keeps the committed report)
# Every run: the goal set's goals and seeds 0-19 (SEEDS=0-1 for a quick look), 15 s per goal, MC dropout
# at the file's own p.
common=(--config "$goal_set" --seeds "${SEEDS:-0-19}" --set scenario.max_time=15 --set ensemble.dropout_p=null)
converged=(--set mpc.solver.method=box_ddp)
sweep lambda_0.7 --grid "model.weights=$models" "${converged[@]}" --set 'controllers=["neural_mpc","dropout_mpc"]'
sweep lambda_0.5 --grid "model.weights=$models" "${converged[@]}" --set 'controllers=["dropout_mpc"]' \
  --set ensemble.lambda=0.5
sweep oracle "${converged[@]}" --set 'controllers=["oracle_mpc"]'
sweep slsqp_budget --grid "model.weights=data/jackal_mlp.json,data/zoo/unbiased.json" \
  --set mpc.solver.method=slsqp --set 'controllers=["neural_mpc","dropout_mpc"]'
# Which solver, which minimum: converged SLSQP (unblocked, <= 1000 evaluations) on the shipped model,
# neural MPC only (one solve per step; the Dropout MPC ensemble with converged SLSQP would take hours).
sweep slsqp_converged --set mpc.solver.method=slsqp --set mpc.solver.slsqp.blocking.length=1 \
  --set mpc.solver.slsqp.maxeval=1000 --set 'controllers=["neural_mpc"]'
sweep own_warm --grid "model.weights=data/jackal_mlp.json,data/zoo/paper.json,data/zoo/overtrained.json" \
  "${converged[@]}" --set ensemble.warm_start=own --set 'controllers=["neural_mpc","dropout_mpc"]'
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 scripts/tool.py study_overfit "$runs" "$out" --elapsed "$elapsed" --commit "$stamp_commit" > /dev/null
echo "study_overfit: $out/report.md, summary.csv and figures in $elapsed s"
