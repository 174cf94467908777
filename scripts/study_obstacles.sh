#!/usr/bin/env bash
# Issue 25: does uncertainty pay where a wrong prediction costs a collision? Every model of the zoo
# x the obstacle set (configs/obstacles/, 6 scenarios) x 20 paired noise seeds, with neural MPC,
# Dropout MPC, cautious Dropout MPC (margins k sigma, k = 2) and scenario MPC (one SLSQP input
# against all members); the oracle once per scenario and seed (it does not use the network); and
# scenario MPC's cost per step against M on the shipped model.
#   results/study_obstacles/{report.md, summary.csv, outcomes.png}  (committed)
#   results/study_obstacles/runs/   the sweeps' run directories (not committed)
# About 45 min on the 2-core machine (the report states the measured time).
#   scripts/study_obstacles.sh                 every sweep on this machine (2 worker processes)
#   scripts/study_obstacles.sh --slurm [-- SBATCH_OPTIONS...]
#                                              every sweep through scripts/slurm_sweep.sh --wait,
#                                              CHUNK (default 50) jobs per array task (docs/slurm.md)
# SEEDS=0-1 OUT=/tmp/x for a quick look that keeps the committed report (MODELS, OBSTACLES,
# SCALING_M and SCALING_SEEDS narrow it further); EXE=PATH runs that build instead of building
# ./build (a build that is in use by something else).
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
source scripts/study_common.sh
study_setup study_obstacles "$@"
bases=()
# shellcheck disable=SC2086  # OBSTACLES: a space-separated list of scenario files instead
for s in ${OBSTACLES:-configs/obstacles/*.json}; do bases+=(--base "$s"); done
# Every run: 10 s per scenario (the oracle needs 2-5 s), MC dropout at the file's own p, one solver
# thread per run (two runs at a time use the two cores; results do not depend on the thread count).
common=(--set scenario.max_time=10 --set ensemble.dropout_p=null --set ensemble.threads=1)
sweep zoo "${bases[@]}" --grid "model.weights=$models" --seeds "${SEEDS:-0-19}" \
  --set 'controllers=["neural_mpc","dropout_mpc","cautious_dropout_mpc","scenario_mpc"]'
sweep oracle "${bases[@]}" --seeds "${SEEDS:-0-19}" --set 'controllers=["oracle_mpc"]'
# Scenario MPC's cost against M (one SLSQP problem with M rollouts and M x N x obstacles rows),
# beside Dropout MPC's (M + 1 box_ddp solves), on the shipped model, seeds 0-2, in the scenarios with
# the fewest (1) and the most (9) obstacles.
sweep scaling --base configs/obstacles/close_pass.json --base configs/obstacles/corridor_pillar.json --grid "ensemble.M=${SCALING_M:-2,5,10,20}" --seeds "${SCALING_SEEDS:-0-2}" --set 'controllers=["dropout_mpc","scenario_mpc"]'
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 scripts/tool.py study_obstacles "$runs" "$out" --elapsed "$elapsed" --commit "$stamp_commit" > /dev/null
echo "study_obstacles: $out/report.md, summary.csv and outcomes.png in $elapsed s"
