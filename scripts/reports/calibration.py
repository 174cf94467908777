"""Markdown tables of the uncertainty calibration of a sweep over uncertainty.model.

    /usr/bin/python3 scripts/tool.py calibration SWEEP_DIR

SWEEP_DIR/<scenario>/<job>/ are run directories. Per scenario (and both pooled), controller and
uncertainty.model: the share of steps whose realized next state lies within 1 and 2 reported
std of the predicted mean, and the mean Gaussian NLL, per component (x, y, theta), pooled over
the runs' steps. Brackets: 95 % percentile-bootstrap intervals over the runs (seeds), 2000
resamples, numpy seed 0. Then issue 12's target check for Dropout MPC over both scenarios.
Then, where the calibrated runs carry conformal intervals (calibrate's calibration.intervals),
their coverage per level and component, with issue 22's target (0.68 +- 0.05, 0.95 +- 0.03), and
the excess kurtosis of z = e / s (calibration.csv, pooled over the steps; 0 for a Gaussian).
"""
import sys

if __name__ == "__main__" and any(a in ("-h", "--help") for a in sys.argv[1:]):
    print(__doc__.strip())
    sys.exit(0)
import csv
import os

import numpy as np

from dropout_mpc import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's
from dropout_mpc.stats import bootstrap_ratio_of_sums, excess_kurtosis  # noqa: E402

MODELS = ("epistemic", "predictive", "calibrated")
CONTROLLERS = ("dropout_mpc", "neural_mpc")


def load(sweep):
    runs = []  # (scenario, model, seed, controller, steps[3], in1[3], in2[3], nll_sum[3])
    for d in rundir.sweep_runs(sweep):
        cfg = rundir.config(d)
        for ctrl in CONTROLLERS:
            c = rundir.metrics(d, ctrl)["calibration"]
            n = np.array(c["steps"], float)

            def val(k, c=c, n=n):
                return np.nan_to_num(np.array([np.nan if v is None else v for v in c[k]], float)) * n

            runs.append(
                (
                    cfg["scenario"]["name"],
                    c["model"],
                    cfg["plant"]["seed"],
                    ctrl,
                    n,
                    val("coverage_1sigma"),
                    val("coverage_2sigma"),
                    val("mean_nll"),
                    c.get("interval_levels"),
                    [np.array(v, float) * n for v in c.get("interval_coverage", [])],
                    os.path.join(d, ctrl, rundir.CALIBRATION),
                )
            )
    if not runs:
        sys.exit(f"tool.py calibration: {sweep}: no finished runs")
    return runs


def pooled(rows, rng):
    """Pooled (1-sigma, 2-sigma, NLL) per component and their bootstrap intervals over the rows."""
    n = np.array([r[4] for r in rows])
    got = bootstrap_ratio_of_sums([[r[k] for r in rows] for k in (5, 6, 7)], n, rng)
    point, lo, hi = ([g[j] for g in got] for j in range(3))
    return point, lo, hi, int(n.sum(0)[0])


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: tool.py calibration SWEEP_DIR")
    runs = load(sys.argv[1])
    rng = np.random.default_rng(0)
    scenarios = sorted({r[0] for r in runs})
    seeds = sorted({r[2] for r in runs})
    print(
        f"Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)} per cell); pooled over the runs' steps; "
        "[95 % bootstrap interval over runs]. A calibrated Gaussian std gives 0.683 and 0.954.\n"
    )
    print(
        "| scenario | controller | uncertainty.model | steps | within 1 std (x, y, theta) | "
        "within 2 std (x, y, theta) | mean NLL (x, y, theta) |"
    )
    print("|---|---|---|---|---|---|---|")
    results = {}
    for sc in scenarios + ["both"]:
        for ctrl in CONTROLLERS:
            for model in MODELS:
                rows = [r for r in runs if (sc == "both" or r[0] == sc) and r[3] == ctrl and r[1] == model]
                if not rows:
                    continue
                point, lo, hi, steps = pooled(rows, rng)
                results[(sc, ctrl, model)] = (point, lo, hi)
                cells = []
                for k in range(3):
                    fmt = "{:.2f}" if k < 2 else "{:.2f}"
                    cells.append(
                        ", ".join(
                            f"{fmt.format(point[k][j])} [{fmt.format(lo[k][j])}, {fmt.format(hi[k][j])}]"
                            for j in range(3)
                        )
                    )
                name = {"dropout_mpc": "Dropout MPC", "neural_mpc": "neural MPC"}[ctrl]
                print(f"| {sc} | {name} | {model} | {steps} | " + " | ".join(cells) + " |")
    print(
        "\nIssue 12's target for Dropout MPC over both scenarios "
        "(1 std: 0.68 +- 0.07, 2 std: 0.95 +- 0.03 per component; NLL below epistemic):\n"
    )
    print(
        "| uncertainty.model | 1 std in [0.61, 0.75] (x, y, theta) | 2 std in [0.92, 0.98] (x, y, theta) | "
        "NLL below epistemic (x, y, theta) |"
    )
    print("|---|---|---|---|")
    base = results.get(("both", "dropout_mpc", "epistemic"))
    for model in MODELS:
        r = results.get(("both", "dropout_mpc", model))
        if r is None:
            continue
        p = r[0]
        ok1 = ", ".join("yes" if 0.61 <= v <= 0.75 else "no" for v in p[0])
        ok2 = ", ".join("yes" if 0.92 <= v <= 0.98 else "no" for v in p[1])
        ok3 = (
            "-"
            if base is None or model == "epistemic"
            else ", ".join("yes" if v < b else "no" for v, b in zip(p[2], base[0][2]))
        )
        print(f"| {model} | {ok1} | {ok2} | {ok3} |")
    intervals(runs, scenarios, rng)


def kurtosis(paths):
    """The excess kurtosis of z per component, pooled over the steps of the calibration.csv files."""
    z = {k: [] for k in ("z_x", "z_y", "z_theta")}
    for p in paths:
        with open(p, newline="") as f:
            for row in csv.DictReader(f):
                for k in z:
                    z[k].append(float(row[k]))
    return [excess_kurtosis(z[k]) for k in ("z_x", "z_y", "z_theta")]


def intervals(runs, scenarios, rng):
    cal = [r for r in runs if r[1] == "calibrated" and r[8]]
    if not cal:
        return
    levels = cal[0][8]
    print(
        "\nConformal intervals of the calibrated std (`uncertainty.csv`'s `lo_*`/`hi_*`: mean +- q s, q from "
        "`calibrate`'s split conformal fit on the calibration runs, which share no seed and goal with these): "
        "share of steps inside, [95 % bootstrap over runs]; excess kurtosis of z = e / s pooled over the steps.\n"
    )
    print(
        "| scenario | controller | steps | "
        + " | ".join(f"inside at {a:g} (x, y, theta)" for a in levels)
        + " | z excess kurtosis (x, y, theta) |"
    )
    print("|---|---|---|" + "---|" * len(levels) + "---|")
    both = {}
    for sc in scenarios + ["both"]:
        for ctrl in CONTROLLERS:
            rows = [r for r in cal if (sc == "both" or r[0] == sc) and r[3] == ctrl]
            if not rows:
                continue
            n = np.array([r[4] for r in rows])
            cells = []
            for li in range(len(levels)):
                ((point, lo, hi),) = bootstrap_ratio_of_sums([[r[9][li] for r in rows]], n, rng)
                cells.append(", ".join(f"{point[j]:.3f} [{lo[j]:.3f}, {hi[j]:.3f}]" for j in range(3)))
                if sc == "both":
                    both[(ctrl, li)] = point
            k = kurtosis([r[10] for r in rows])
            name = {"dropout_mpc": "Dropout MPC", "neural_mpc": "neural MPC"}[ctrl]
            print(
                f"| {sc} | {name} | {int(n.sum(0)[0])} | "
                + " | ".join(cells)
                + " | "
                + ", ".join(f"{v:.2f}" for v in k)
                + " |"
            )
    tol = {0.68: 0.05, 0.95: 0.03}
    print("\nIssue 22's target for the intervals, over both scenarios (0.68 +- 0.05, 0.95 +- 0.03 per component):\n")
    print("| controller | " + " | ".join(f"{a:g} (x, y, theta)" for a in levels if a in tol) + " |")
    print("|---|" + "---|" * sum(a in tol for a in levels))
    for ctrl in CONTROLLERS:
        cells = []
        for li, a in enumerate(levels):
            if a in tol and (ctrl, li) in both:
                cells.append(", ".join("yes" if abs(v - a) <= tol[a] + 1e-12 else "no" for v in both[(ctrl, li)]))
        name = {"dropout_mpc": "Dropout MPC", "neural_mpc": "neural MPC"}[ctrl]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
