"""scripts/bench.sh's table: the medians of results/bench.json (Google Benchmark).

    tool.py bench
"""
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
