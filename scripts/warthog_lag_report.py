#!/usr/bin/python3
"""The report of scripts/warthog_lag.sh, from its runs directory.

usage: warthog_lag_report.py RUNS DELAY TIME_CONSTANTS

Reads RUNS/control_delay_{0,DELAY}/summary.csv (one row per model, scenario and seed).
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
MODELS = {"data/warthog_mlp.json": "kinematic", "data/warthog_velocity_mlp.json": "velocity-state"}
print("# The Warthog on its fitted lag-and-delay plant\n")
print(f"Plant: `fit-plant --lag` on data/robot_logs/warthog_grass.csv: slip and noise as the shipped Warthog "
      f"configs, actuator time constants {tc[0]:.3f} s (v) and {tc[1]:.3f} s (omega), delay {delay} s. Models: the "
      "shipped kinematic data/warthog_mlp.json (inputs v, omega) and velocity-state data/warthog_velocity_mlp.json "
      "(inputs v, omega, v_b, omega_b), both trained on the same log. Scenarios configs/warthog_parking.json and "
      "configs/warthog_point_goal.json, plant seeds 0-9. Success with its 95 % Wilson interval; time to goal over "
      "the runs that reached it, mean and sd.\n")
total = {}
print("| model | control.delay [s] | scenario | controller | reached | time to goal [s] | path length [m] |")
print("|---|---|---|---|---|---|---|")
for weights, model in MODELS.items():
    for cd in ("0", delay):
        with open(f"{runs}/control_delay_{cd}/summary.csv", newline="") as f:
            rows = [r for r in csv.DictReader(f) if r["model.weights"] == weights]
        for sc in sorted({r["scenario"] for r in rows}):
            mine = [r for r in rows if r["scenario"] == sc]
            for c in CONTROLLERS:
                ok = [r for r in mine if r[f"{c}_reached"] in ("1", "true")]
                lo, hi = wilson(len(ok), len(mine))
                t = np.array([float(r[f"{c}_time_to_goal"]) for r in ok])
                p = np.array([float(r[f"{c}_path_length"]) for r in mine])
                tt = f"{t.mean():.1f} +- {t.std(ddof=1):.1f}" if len(t) > 1 else "-"
                print(f"| {model} | {cd} | {sc} | {c} | {len(ok)}/{len(mine)} [{lo:.2f}-{hi:.2f}] | {tt} | "
                      f"{p.mean():.1f} |")
                k, n, ts = total.get((model, cd, c), (0, 0, []))
                total[(model, cd, c)] = (k + len(ok), n + len(mine), ts + list(t))


def line(model, cd):
    def one(c):
        k, n, ts = total[(model, cd, c)]
        lo, hi = wilson(k, n)
        return f"{c} {k}/{n} [{lo:.2f}-{hi:.2f}] (time to goal {np.mean(ts):.1f} s)"
    return "; ".join(one(c) for c in CONTROLLERS)


print("\nPlain reading, over both scenarios:")
for model in MODELS.values():
    print(f"- {model} model: without compensation {line(model, '0')}; compensating the {delay} s delay "
          f"{line(model, delay)}.")
print("- The compensation predicts over the delay with the controller's own model: the kinematic network knows "
      "neither the lag nor the delay, the velocity-state network has learned the lag from the log's previous "
      "rates; the state either solves from is still a prediction. Each cell is 10 seeds: intervals this wide "
      "separate only large differences.")
