#!/usr/bin/env bash
# The main job: install what is missing, build, run both scenarios on the shipped defaults and
# draw their figures into the run directories (results/parking, results/point_goal).
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh
for scenario in parking point_goal; do
  ./build/dropout_mpc run --config "configs/${scenario}.json" --force
  /usr/bin/python3 scripts/tool.py plot_run "results/${scenario}"
done
