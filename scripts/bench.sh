#!/usr/bin/env bash
# Builds Release and runs the Google Benchmark suite; prints a Markdown table of medians over
# repetitions and writes it to results/bench.md (the raw JSON to results/bench.json).
#   scripts/bench.sh [extra benchmark flags, e.g. --benchmark_filter=BM_Solve]
case "${1:-}" in -h | --help) sed -n '2,/^[^#]/s/^# \{0,1\}//p' "$0"; exit 0 ;; esac
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null
scripts/build.sh >/dev/null
mkdir -p results
./build/dropout_mpc_bench --benchmark_repetitions="${REPS:-5}" --benchmark_report_aggregates_only=true \
  --benchmark_out=results/bench.json --benchmark_out_format=json "$@" >/dev/null
/usr/bin/python3 - <<'PY' | tee results/bench.md
import json
d = json.load(open("results/bench.json"))
ctx = d["context"]
print(f"Google Benchmark, {ctx['num_cpus']} CPUs @ {ctx['mhz_per_cpu']} MHz, {ctx.get('library_build_type', '?')} "
      f"benchmark library; medians of {d['benchmarks'][0].get('repetitions', '?')} repetitions\n")
print("| benchmark | median time | unit | extra |\n|---|---|---|---|")
for b in d["benchmarks"]:
    if b.get("aggregate_name") != "median":
        continue
    name = b["run_name"]
    extra = f"{b['evals']:.0f} objective evals/solve" if "evals" in b else ""
    if "iters" in b:
        extra += f", {b['iters']:.0f} iterations"
    print(f"| {name} | {b['real_time']:.3g} | {b['time_unit']} | {extra} |")
PY
