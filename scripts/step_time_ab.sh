#!/usr/bin/env bash
# Step times of two builds of dropout_mpc on the same closed-loop runs, interleaved run by run, so
# that both see the same machine (this VM's speed drifts by up to 1.6x over minutes; a comparison
# of two sweeps made at different times measures the drift as much as the code).
#   scripts/step_time_ab.sh OLD_EXE NEW_EXE [ROUNDS]
# For every round, seed 0-9 and scenario (parking, point_goal), runs the default (box_ddp with the
# feedback warm start) and box_ddp with the members' own warm start (the default before issue 23)
# on both executables one after the other, and budgeted SLSQP (the shipped configs' solver before
# issue 23) on NEW_EXE (the reference the issue's targets compare with); 2 solver
# threads, one run at a time. Prints, per scenario, setting and executable, the median over the
# runs of each run's Dropout MPC step median and p95 (and their ranges), one table per round.
# Both executables must read the solver options under their solver (issue 23 on). Run directories go to ${OUT:-/tmp/step_time_ab} (replaced). About 20 s per round here.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -ge 2 ] || { echo "usage: scripts/step_time_ab.sh OLD_EXE NEW_EXE [ROUNDS]" >&2; exit 2; }
old=$1 new=$2 rounds=${3:-1}
for exe in "$old" "$new"; do [ -x "$exe" ] || { echo "step_time_ab.sh: $exe: not an executable" >&2; exit 2; }; done
out=${OUT:-/tmp/step_time_ab}
seeds=${SEEDS:-0-9}  # SEEDS=A-B: other seeds (a quick look)
# REPORT=FILE: the tables also go to FILE, headed by the command, date and commit (scripts/stamp.sh).
report=${REPORT:-}
source scripts/stamp.sh
tables=$(mktemp)
trap 'rm -f "$tables"' EXIT
bd="--set mpc.solver.method=box_ddp"
for round in $(seq 1 "$rounds"); do
  rm -rf "$out" && mkdir -p "$out"
  for seed in $(seed_list "$seeds"); do
    for sc in parking point_goal; do
      for setting in slsqp_budget15 default box_ddp_own; do
        case $setting in
          slsqp_budget15) set_args="--set mpc.solver.method=slsqp" ;;
          default) set_args="$bd --set ensemble.warm_start=feedback" ;;
          box_ddp_own) set_args="$bd --set ensemble.warm_start=own" ;;
        esac
        for which in old new; do
          [ "$setting" = slsqp_budget15 ] && [ "$which" = old ] && continue
          exe=$new; [ "$which" = old ] && exe=$old
          # shellcheck disable=SC2086
          "$exe" run --config "configs/$sc.json" --seed "$seed" --set ensemble.threads=2 $set_args \
            --out "$out/$sc@$seed@$setting@$which" >/dev/null
        done
      done
    done
  done
  { echo; echo "round $round of $rounds:"; echo; } | tee -a "$tables"
  /usr/bin/python3 scripts/tool.py step_time_ab "$out" | tee -a "$tables"
done
if [ -n "$report" ]; then
  mkdir -p "$(dirname "$report")"
  {
    echo "# Step times: the converged default against the budgeted SLSQP step (issue 23)"
    echo
    stamp "REPORT=$report scripts/step_time_ab.sh $old $new $rounds"
    echo
    echo "Every seed $seeds and scenario run with each setting one after the other (interleaved, so that all"
    echo "settings see the same machine speed); N = 20, M = 10, 2 solver threads, one run at a time. Per"
    echo "setting the median over the runs of each run's Dropout MPC step median (and p95), and its ratio to"
    echo "the budgeted SLSQP step of the same round. Issue 23's target: the converged default at most 1.0x on"
    echo "both scenarios."
    cat "$tables"
  } > "$report"
  echo "step_time_ab.sh: wrote $report"
fi
