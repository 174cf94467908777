"""The report of scripts/robot_lag.sh, from its runs directory.

usage: tool.py robot_lag RUNS DELAY TIME_CONSTANTS ROBOT LABEL=WEIGHTS...

Reads the sweeps RUNS/control_delay_{0,DELAY} (summary.csv's rows, dropout_mpc.rundir.sweep_rows: one
row per model, scenario and seed); each
LABEL=WEIGHTS names a model of the sweeps' model.weights axis.
"""
import json
import sys

import numpy as np

from dropout_mpc import rundir
from dropout_mpc.stats import mean_sd, wilson_cell

CONTROLLERS = ("neural_mpc", "dropout_mpc")


def line(total, model, cd):
    """One model's success over both scenarios at one control.delay, per controller."""

    def one(c):
        k, n, ts = total[(model, cd, c)]
        return f"{c} {wilson_cell(k, n)} (time to goal {np.mean(ts):.1f} s)"

    return "; ".join(one(c) for c in CONTROLLERS)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) < 5 or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if argv and argv[0] in ("-h", "--help") else 2)
    runs, delay, tc, robot = argv[0], argv[1], json.loads(argv[2]), argv[3]
    models = {w: label for label, w in (a.split("=", 1) for a in argv[4:])}
    seeds = sorted({int(r["seed"]) for r in rundir.sweep_rows(f"{runs}/control_delay_0")})
    print(f"# The {robot.capitalize()} on its fitted lag-and-delay plant\n")
    lag = ", ".join(f"{t:.3f} s ({c})" if t > 0 else f"none ({c})" for t, c in zip(tc, ("v", "omega")))
    print(
        f"Plant: `fit-plant --lag --force` on the {robot}'s log: slip and noise as its scenario configs, actuator "
        f"time constants {lag}, delay {delay} s. fit-plant calls this lag NOT IDENTIFIED on this log (its intervals "
        "are "
        "wider than its estimates: `results/plant_identification/report.md`), so this plant is one the log does not "
        "rule out, not the robot's. Models, both trained on the same log: "
        + "; ".join(f"{label} {w}" for w, label in models.items())
        + f" (kinematic: inputs v, omega; velocity-state: also v_b, omega_b). Both scenarios, plant seeds "
        f"{seeds[0]}-{seeds[-1]}. Success with its 95 % Wilson interval; time to goal over the runs that reached "
        "it, mean and sd.\n"
    )
    total = {}
    print("| model | control.delay [s] | scenario | controller | reached | time to goal [s] | path length [m] |")
    print("|---|---|---|---|---|---|---|")
    for weights, model in models.items():
        for cd in ("0", delay):
            rows = [r for r in rundir.sweep_rows(f"{runs}/control_delay_{cd}") if r["model.weights"] == weights]
            for sc in sorted({r["scenario"] for r in rows}):
                mine = [r for r in rows if r["scenario"] == sc]
                for c in CONTROLLERS:
                    ok = [r for r in mine if rundir.reached(r, c)]
                    t = [float(r[f"{c}_time_to_goal"]) for r in ok]
                    p = np.array([float(r[f"{c}_path_length"]) for r in mine])
                    print(
                        f"| {model} | {cd} | {sc} | {c} | {wilson_cell(len(ok), len(mine))} | {mean_sd(t)} | "
                        f"{p.mean():.1f} |"
                    )
                    k, n, ts = total.get((model, cd, c), (0, 0, []))
                    total[(model, cd, c)] = (k + len(ok), n + len(mine), ts + list(t))
    print("\nPlain reading, over both scenarios:")
    for model in models.values():
        print(
            f"- {model} model: without compensation {line(total, model, '0')}; compensating the {delay} s delay "
            f"{line(total, model, delay)}."
        )
    print(
        "- The compensation predicts over the delay with the controller's own model: the kinematic network knows "
        "neither the lag nor the delay, the velocity-state network has learned the lag from the log's previous "
        f"rates; the state either solves from is still a prediction. Each cell is {len(seeds)} seeds: intervals "
        "this wide separate only large differences."
    )
    missed = []
    for weights, model in models.items():
        for r in rundir.sweep_rows(f"{runs}/control_delay_{delay}"):
            for c in CONTROLLERS:
                if r["model.weights"] == weights and not rundir.reached(r, c):
                    missed.append(
                        f"{model} {c} {r['scenario']} seed {r['seed']} (final position error "
                        f"{float(r[f'{c}_final_position_error']):.3f} m)"
                    )
    print("- Compensated runs that did not reach the goal: " + ("; ".join(missed) if missed else "none") + ".")


if __name__ == "__main__":
    main()
