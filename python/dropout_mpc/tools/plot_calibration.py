"""Reliability diagram and z-score histograms of the reported next-state std.

    /usr/bin/python3 scripts/tool.py plot_calibration [--out FILE.png] [--title TEXT] RUN_DIR...

Pools the steps of every RUN_DIR's calibration.csv per controller (neural MPC, Dropout MPC) and
draws, per component (x, y, theta):
  - top row: expected against observed coverage of the central interval mean +- z_p std, with
    z_p the N(0, 1) quantile of (1 + p) / 2, for levels p = 0.10, 0.15, ..., 0.95, 0.99 (a
    calibrated Gaussian std lies on the diagonal);
  - bottom row: the histogram of z = error / std against the N(0, 1) density.
The std is the one each run reported (its metrics.json "calibration.model"); runs of one
uncertainty.model belong in one figure, which the title should say. Writes FILE.png (default
calibration.png in the first RUN_DIR).
"""
import argparse
import csv
import os
import sys
from statistics import NormalDist

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's

CONTROLLERS = [("neural_mpc", "Neural MPC", "tab:blue"), ("dropout_mpc", "Dropout MPC", "tab:red")]
COMPONENTS = ("x", "y", "theta")
LEVELS = np.append(np.arange(0.10, 0.951, 0.05), 0.99)


def read_z(path):
    """The z columns of one calibration.csv as an (n, 3) array."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = [c for c in ("z_x", "z_y", "z_theta") if rows and c not in rows[0]]
    if missing:
        sys.exit(f"tool.py plot_calibration: {path}: missing column {missing[0]}")
    return np.array([[float(r["z_" + c]) for c in COMPONENTS] for r in rows]).reshape(-1, 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="run directories")
    ap.add_argument("--out", help="output PNG (default RUN_DIR/calibration.png of the first run)")
    ap.add_argument("--title", default="", help="figure title (say which uncertainty.model)")
    a = ap.parse_args()
    models = set()
    z = {}
    for run in a.runs:
        rundir.require_complete(run, "tool.py plot_calibration")
        for ctrl, _, _ in CONTROLLERS:
            z.setdefault(ctrl, []).append(read_z(os.path.join(run, ctrl, rundir.CALIBRATION)))
            models.add(rundir.metrics(run, ctrl)["calibration"].get("model", "epistemic"))
    if len(models) > 1:
        print(f"tool.py plot_calibration: warning: the runs report different models {sorted(models)}", file=sys.stderr)
    fig, ax = plt.subplots(2, 3, figsize=(13, 7.5))
    zq = np.array([NormalDist().inv_cdf((1 + p) / 2) for p in LEVELS])
    grid = np.linspace(-4, 4, 200)
    for ctrl, label, color in CONTROLLERS:
        Z = np.concatenate(z[ctrl])
        for j, comp in enumerate(COMPONENTS):
            zj = Z[:, j][np.isfinite(Z[:, j])]
            observed = [(np.abs(zj) <= q).mean() if zj.size else np.nan for q in zq]
            ax[0, j].plot(LEVELS, observed, "o-", color=color, ms=3, label=f"{label} ({zj.size} steps)")
            ax[1, j].hist(
                np.clip(zj, -6, 6), bins=np.linspace(-6, 6, 49), density=True, histtype="step", color=color, label=label
            )
    for j, comp in enumerate(COMPONENTS):
        ax[0, j].plot([0, 1], [0, 1], "k:", lw=1, label="calibrated")
        ax[0, j].set(
            xlim=(0, 1),
            ylim=(0, 1),
            xlabel="expected coverage",
            ylabel="observed coverage",
            title=f"{comp}: reliability",
        )
        ax[0, j].legend(fontsize=8, loc="upper left")
        ax[1, j].plot(grid, np.exp(-(grid**2) / 2) / np.sqrt(2 * np.pi), "k:", lw=1, label="N(0, 1)")
        ax[1, j].set(xlabel=f"z_{comp} (clipped to +-6)", ylabel="density", title=f"{comp}: z = error / std")
        ax[1, j].legend(fontsize=8)
    fig.suptitle(a.title or f"{len(a.runs)} runs, uncertainty.model = {', '.join(sorted(models))}")
    fig.tight_layout()
    out = a.out or os.path.join(a.runs[0], "calibration.png")
    fig.savefig(out, dpi=110)
    print(f"tool.py plot_calibration: wrote {out}")


if __name__ == "__main__":
    main()
