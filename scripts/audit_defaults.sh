#!/usr/bin/env bash
# Issue 23: are the shipped configs' member solves converged? Both shipped scenarios
# (configs/parking.json, configs/point_goal.json), seeds SEEDS (default 0-9), with the default
# member solver (converged box_ddp) and with SLSQP's own budgeted defaults (one key:
# mpc.solver.method=slsqp); `audit --every EVERY (default 5) --restarts 0` re-solves every audited
# solve against the local reference (docs/subcommands.md, `audit`). Per scenario and solver: the median over the
# runs of each run's median_rel_gap and p95_rel_gap, and of the members' median_spearman; the
# discordant voter pairs pooled over the runs, split into same basin and another basin.
#   results/audit_defaults/report.md  (committed; the script states its date, commit and run time)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/audit_defaults}  # OUT=DIR: elsewhere (the tests)
rm -rf "$out/runs"
mkdir -p "$out/runs"
start=$(date +%s)
for solver in box_ddp slsqp; do
  $exe sweep --base configs/parking.json --base configs/point_goal.json --seeds "${SEEDS:-0-9}" --jobs 2 \
    --set mpc.solver.method=$solver --out "$out/runs/$solver" > /dev/null 2>&1
  for run in "$out/runs/$solver"/*/*/; do
    $exe audit "$run" --every "${EVERY:-5}" --restarts 0 --threads 2 > /dev/null
  done
done
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 scripts/tool.py audit_defaults "$out" "$elapsed" "${SEEDS:-0-9}" "${EVERY:-5}" "$stamp_commit" | tee "$out/report.md"
