#!/usr/bin/env bash
# Builds Release and runs the Google Benchmark suite; prints a Markdown table of medians over
# repetitions and writes it to results/bench.md (the raw JSON to results/bench.json).
#   scripts/bench.sh [extra benchmark flags, e.g. --benchmark_filter=BM_Solve]
# REPS: repetitions (default 5); OUT=DIR: bench.json and bench.md there; BENCH=PATH: that benchmark
# executable, nothing built.
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
bench=${BENCH:-}
[ -n "$bench" ] || { scripts/setup.sh >/dev/null; scripts/build.sh >/dev/null; bench=./build/dropout_mpc_bench; }
out=${OUT:-results}
mkdir -p "$out"
"$bench" --benchmark_repetitions="${REPS:-5}" --benchmark_report_aggregates_only=true \
  --benchmark_out="$out/bench.json" --benchmark_out_format=json "$@" >/dev/null
/usr/bin/python3 scripts/tool.py bench "$out/bench.json" | tee "$out/bench.md"
