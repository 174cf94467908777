#!/usr/bin/env bash
# Issue 38's speed targets: a control step from Python against the step inside `dropout_mpc run`
# (same config and seeds, interleaved round by round; the per-call overhead in microseconds), and
# two controllers stepped in two Python threads against one after the other (bench/python_step.py).
#   scripts/python_step_time.sh [ROUNDS] [CONFIG]   (default 10 rounds, configs/parking.json)
#   results/python/step_time.md  (committed; stamped with command, date, commit)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
rounds=${1:-10}
config=${2:-configs/parking.json}
dir=${OUT:-results/python}  # OUT=DIR: elsewhere (the tests)
mkdir -p "$dir"
body=$(PYTHONPATH=build/python /usr/bin/python3 bench/python_step.py "$exe" "$config" "$rounds")
{ stamp "scripts/python_step_time.sh $*"; echo; echo "# Stepping from Python"; echo; echo "$body"; } > "$dir/step_time.md"
echo "python_step_time.sh: wrote $dir/step_time.md"
