#!/usr/bin/env bash
# Issue 36's smoothness targets, measured: the input-rate term (mpc.R_delta), the rate limits
# (mpc.du_max) and the model-range input box (mpc.input_bounds) on the Warthog, seeds 0-9, both
# goals, and the same rate term on the Jackal over the goal set x 20 seeds. Writes
# results/smoothness/report.md (and the sweeps under results/smoothness/runs/).
#   scripts/smoothness_study.sh             (SEEDS: the Warthog's, default 0-9; JSEEDS: the Jackal's, 0-19;
#                                            GOAL_SET: the Jackal's goals; OUT=DIR: a quick look elsewhere)
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
[ $# -eq 0 ] || { echo "smoothness_study.sh: no arguments expected (see --help)" >&2; exit 2; }
cd "$(dirname "$0")/.." && source scripts/stamp.sh
build_tool
out=${OUT:-results/smoothness}
rm -rf "$out/runs"
mkdir -p "$out/runs"
# The rate and bound keys as they were before issue 36 (what "before" means below).
old=(--set 'mpc.R_delta=[0.0,0.0]' --set 'mpc.du_max=[null,null]')
warthog=(--base configs/warthog_parking.json --base configs/warthog_point_goal.json --seeds "${SEEDS:-0-9}" --jobs 2)
$exe sweep "${warthog[@]}" "${old[@]}" --set mpc.input_bounds=config --out "$out/runs/warthog_before" >/dev/null
$exe sweep "${warthog[@]}" "${old[@]}" --set mpc.input_bounds=model_range --out "$out/runs/warthog_range_only" >/dev/null
$exe sweep "${warthog[@]}" --out "$out/runs/warthog_shipped" >/dev/null
# The Jackal: as the overfit study runs the goal set (max_time 15 s, the model's own dropout p).
jackal=(--config "$goal_set" --seeds "${JSEEDS:-0-19}" --set scenario.max_time=15 --set ensemble.dropout_p=null
        --jobs 2)
$exe sweep "${jackal[@]}" "${old[@]}" --out "$out/runs/jackal_before" >/dev/null
# The Warthog's rate weight (its configs' mpc.R_delta), without its rate limits: a Jackal's are its own.
$exe sweep "${jackal[@]}" "${old[@]}" --set "mpc.R_delta=$(/usr/bin/python3 -c 'import json; print(json.dumps(json.load(open("configs/warthog_parking.json"))["mpc"]["R_delta"]))')" \
  --out "$out/runs/jackal_after" >/dev/null
{ stamp "scripts/smoothness_study.sh"; echo; /usr/bin/python3 scripts/tool.py smoothness "$out"; } > "$out/report.md"
cat "$out/report.md"
