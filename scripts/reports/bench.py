"""scripts/bench.sh's table: the medians over the repetitions of a Google Benchmark JSON file (with
one repetition, Google Benchmark writes no aggregates: that run's own time).

    tool.py bench [BENCH_JSON]   (default results/bench.json)
"""
import json
import sys


def table(d):
    ctx, runs = d["context"], d["benchmarks"]
    medians = [b for b in runs if b.get("aggregate_name") == "median"]
    rows = medians or [b for b in runs if b.get("run_type", "iteration") == "iteration"]
    reps = runs[0].get("repetitions", 1) if runs else 0
    what = f"medians of {reps} repetitions" if medians else "one repetition each (no median)"
    lines = [
        f"Google Benchmark, {ctx['num_cpus']} CPUs @ {ctx['mhz_per_cpu']} MHz, "
        f"{ctx.get('library_build_type', '?')} benchmark library; {what}\n",
        "| benchmark | median time | unit | extra |",
        "|---|---|---|---|",
    ]
    for b in rows:
        extra = f"{b['evals']:.0f} objective evals/solve" if "evals" in b else ""
        if "iters" in b:
            extra += f", {b['iters']:.0f} iterations"
        lines.append(f"| {b.get('run_name', b['name'])} | {b['real_time']:.3g} | {b['time_unit']} | {extra} |")
    return "\n".join(lines)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    with open(argv[0] if argv else "results/bench.json") as f:
        print(table(json.load(f)))


if __name__ == "__main__":
    main()
