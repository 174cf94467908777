#!/usr/bin/python3
"""The report of scripts/warthog_lag.sh, from its runs directory.

usage: warthog_lag_report.py RUNS DELAY TIME_CONSTANTS

Reads RUNS/control_delay_{0,DELAY}/summary.csv (one row per scenario and seed).
"""
import csv
import json
import sys

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from stats import wilson  # noqa: E402

if len(sys.argv) != 4 or sys.argv[1] in ("-h", "--help"):
    print(__doc__.strip())
    sys.exit(0 if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help") else 2)
runs, delay, tc = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
CONTROLLERS = ("neural_mpc", "dropout_mpc")
print("# The Warthog on its fitted lag-and-delay plant\n")
print(f"Plant: `fit-plant --lag` on data/robot_logs/warthog_grass.csv: slip and noise as the shipped Warthog "
      f"configs, actuator time constants {tc[0]:.3f} s (v) and {tc[1]:.3f} s (omega), delay {delay} s. Model: the "
      "shipped kinematic data/warthog_mlp.json. Scenarios configs/warthog_parking.json and "
      "configs/warthog_point_goal.json, plant seeds 0-9. Success with its 95 % Wilson interval; time to goal over "
      "the runs that reached it, mean and sd.\n")
total = {}
print("| control.delay [s] | scenario | controller | reached | time to goal [s] | path length [m] |")
print("|---|---|---|---|---|---|")
for cd in ("0", delay):
    with open(f"{runs}/control_delay_{cd}/summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for sc in sorted({r["scenario"] for r in rows}):
        mine = [r for r in rows if r["scenario"] == sc]
        for c in CONTROLLERS:
            ok = [r for r in mine if r[f"{c}_reached"] in ("1", "true")]
            lo, hi = wilson(len(ok), len(mine))
            t = np.array([float(r[f"{c}_time_to_goal"]) for r in ok])
            p = np.array([float(r[f"{c}_path_length"]) for r in mine])
            tt = f"{t.mean():.1f} +- {t.std(ddof=1):.1f}" if len(t) > 1 else "-"
            print(f"| {cd} | {sc} | {c} | {len(ok)}/{len(mine)} [{lo:.2f}-{hi:.2f}] | {tt} | {p.mean():.1f} |")
            k, n, ts = total.get((cd, c), (0, 0, []))
            total[(cd, c)] = (k + len(ok), n + len(mine), ts + list(t))
def line(cd):
    return "; ".join(f"{c} {total[(cd, c)][0]}/{total[(cd, c)][1]} (time to goal {np.mean(total[(cd, c)][2]):.1f} s)"
                     for c in CONTROLLERS)


print(f"\nPlain reading, over both scenarios: without compensation {line('0')}; compensating the {delay} s "
      f"delay {line(delay)}. The compensation predicts over the delay with the kinematic network, which knows "
      "neither the lag nor the delay itself; the state it solves from is still a prediction.")
