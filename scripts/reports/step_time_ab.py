"""scripts/step_time_ab.sh's table of one round: step medians and p95 per scenario, setting and build.

    tool.py step_time_ab OUT
"""
import collections
import glob
import json
import statistics
import sys
from dropout_mpc.rundir import METRICS


def main():
    med, p95 = collections.defaultdict(list), collections.defaultdict(list)
    for f in glob.glob(f"{sys.argv[1]}/*/dropout_mpc/{METRICS}"):
        sc, _seed, setting, which = f.split("/")[-3].split("@")
        t = json.load(open(f))["step_time_ms"]
        med[(sc, setting, which)].append(t["median"])
        p95[(sc, setting, which)].append(t["p95"])
    print(
        "| scenario | setting | build | runs | step median [ms] (range) | step p95 [ms] (range) | median / budgeted "
        "SLSQP's |"
    )
    print("|---|---|---|---|---|---|---|")
    for k in sorted(med):
        m, p = med[k], p95[k]
        ref = med.get((k[0], "slsqp_budget15", "new"))
        ratio = f"{statistics.median(m) / statistics.median(ref):.2f}x" if ref else ""
        print(
            f"| {k[0]} | {k[1]} | {k[2]} | {len(m)} | {statistics.median(m):.2f} ({min(m):.2f}-{max(m):.2f}) "
            f"| {statistics.median(p):.2f} ({min(p):.2f}-{max(p):.2f}) | {ratio} |"
        )


if __name__ == "__main__":
    main()
