#!/usr/bin/env bash
# Issue 11's side-by-side: both scenarios, seeds 0-9, three ways of solving the member NLPs:
#   slsqp_budget15    SLSQP with its own defaults: 15 evaluations per solve, tail move blocking
#   slsqp_converged   SLSQP on design.md's unblocked NLP, up to 1000 evaluations (xtol 1e-6, ftol 1e-8)
#   box_ddp           box_ddp on the unblocked NLP, every solve to its convergence test, each member
#                     warm-started from its own previous solution (ensemble.warm_start = own)
#   box_ddp_feedback  the same, every solve started from the full network's previous solution in
#                     closed loop through its gains (ensemble.warm_start = feedback: the default
#                     since issue 23)
# Runs one job at a time (step times are not shared with another job), audits every run
# (--every ${EVERY:-1}), reruns the M x lambda headline rows with box_ddp, and prints Markdown
# tables (also written to results/solver_comparison/report.md, committed, stamped). OUT=DIR and
# SEEDS (default 0-9) for a quick look that keeps the committed report.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/solver_comparison}
rm -rf "$out"
mkdir -p "$out"
declare -A sets=(
  [slsqp_budget15]="--set mpc.solver.method=slsqp"
  [slsqp_converged]="--set mpc.solver.method=slsqp --set mpc.solver.slsqp.blocking.length=1 --set mpc.solver.slsqp.maxeval=1000"
  [box_ddp]="--set mpc.solver.method=box_ddp --set ensemble.warm_start=own"
  [box_ddp_feedback]="--set mpc.solver.method=box_ddp --set ensemble.warm_start=feedback"
)
for name in slsqp_budget15 slsqp_converged box_ddp box_ddp_feedback; do
  # shellcheck disable=SC2086
  $exe sweep --base configs/parking.json --base configs/point_goal.json --seeds "${SEEDS:-0-9}" --jobs 1 \
    --set ensemble.threads=2 ${sets[$name]} --out "$out/$name" >/dev/null
  for run in "$out/$name"/*/*/; do
    [ -f "$run/dropout_mpc/audit.json" ] || $exe audit "$run" --every "${EVERY:-1}" >/dev/null
  done
done
# The M x lambda headline rows (lambda = 0.7 for every M; M = 10 for every lambda) with box_ddp,
# with the members' own warm start (sweep_box_ddp_*) and with the feedback one (sweep_box_ddp_feedback_*).
for warm in own feedback; do
  bd="--set mpc.solver.method=box_ddp --set ensemble.warm_start=$warm"
  case $warm in own) tag=sweep_box_ddp ;; *) tag=sweep_box_ddp_$warm ;; esac
  # shellcheck disable=SC2086
  $exe sweep --base configs/parking.json --base configs/point_goal.json --seeds "${SEEDS:-0-9}" --jobs 2 $bd \
    --grid ensemble.M=1,2,5,10,20 --grid ensemble.lambda=0.7 --out "$out/${tag}_M" >/dev/null
  # shellcheck disable=SC2086
  $exe sweep --base configs/parking.json --base configs/point_goal.json --seeds "${SEEDS:-0-9}" --jobs 2 $bd \
    --grid ensemble.M=10 --grid ensemble.lambda=0.5,0.6,0.8,0.9,1.0 --out "$out/${tag}_lambda" >/dev/null
done
{ stamp "scripts/solver_comparison.sh"; echo; echo "# Member solvers side by side (issue 11, rerun with issue 23's default)"; echo; /usr/bin/python3 scripts/tool.py solver_comparison "$out"; } | tee "$out/report.md"
