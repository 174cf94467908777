"""Draws a sweep's metrics against M and lambda from SWEEP_DIR/summary.csv.

    /usr/bin/python3 scripts/tool.py plot_sweep SWEEP_DIR [--x ensemble.M] [--hue ensemble.lambda]

For each scenario it writes into SWEEP_DIR:
  sweep_<scenario>_lines.png    Dropout MPC metrics against --x, one line per --hue value:
                                the mean over seeds with a +-1 std band (success rate: the fraction),
                                and neural MPC's mean at each --x (black, dashed) as the baseline
  sweep_<scenario>_heatmaps.png heatmaps over --x x --hue of the seed means, the baseline in each
                                title; success rates on a fixed 0-1 colour scale
Other grid keys, if any, are averaged over.
"""
import argparse
import math
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import InputError, rundir  # noqa: E402

METRICS = [
    ("dropout_mpc_reached", "success rate"),
    ("dropout_mpc_time_to_goal", "time to goal [s]"),
    ("dropout_mpc_final_error_norm", "final error norm"),
    ("dropout_mpc_control_effort", "control effort"),
    ("dropout_mpc_mean_std_x", "mean std of next x [m]"),
    ("dropout_mpc_step_median_ms", "median step time [ms]"),
]


def num(v):
    try:
        return float(v)
    except ValueError:
        return math.nan


def stat(rs, key):
    """Mean and std over the rows' finite values of key (nan, nan when none)."""
    v = np.array([num(r[key]) for r in rs])
    v = v[np.isfinite(v)]
    return (v.mean(), v.std()) if v.size else (math.nan, math.nan)


def baseline(a, sel, key, x=None):
    """Neural MPC's seed mean of the same metric (over every --hue: it has no ensemble), at --x = x
    or over every x."""
    nkey = key.replace("dropout_mpc_", "neural_mpc_", 1)
    rs = [r for r in sel if nkey in r and (x is None or num(r[a.x]) == x)]
    return stat(rs, nkey)[0] if rs else math.nan


def draw_lines(a, scenario, sel, xs, hues, cells):
    """sweep_<scenario>_lines.png."""
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5), layout="constrained")
    for ax, (key, label) in zip(axes.flat, METRICS):
        base = np.array([baseline(a, sel, key, x) for x in xs])
        if np.isfinite(base).any():
            ax.plot(xs, base, color="k", ls="--", marker="x", label="neural MPC")
        for hue in hues:
            m = np.array([stat(cells[(x, hue)], key)[0] for x in xs])
            s = np.array([stat(cells[(x, hue)], key)[1] for x in xs])
            ax.plot(xs, m, marker="o", label=f"{a.hue.split('.')[-1]} = {hue:g}")
            if key != "dropout_mpc_reached":
                ax.fill_between(xs, m - s, m + s, alpha=0.15)
        ax.set_xlabel(a.x)
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if key == "dropout_mpc_reached":
            ax.set_ylim(-0.05, 1.05)  # a rate: its whole range
    axes.flat[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=2)
    fig.suptitle(f"{scenario}: Dropout MPC over seeds (mean, band = +-1 std); neural MPC dashed")
    fig.savefig(os.path.join(a.dir, f"sweep_{scenario}_lines.png"), dpi=110)
    plt.close(fig)


def draw_heatmaps(a, scenario, sel, xs, hues, cells):
    """sweep_<scenario>_heatmaps.png."""
    fig, axes = plt.subplots(2, 3, figsize=(15, 7.5), layout="constrained")
    for ax, (key, label) in zip(axes.flat, METRICS):
        grid = np.array([[stat(cells[(x, hue)], key)[0] for x in xs] for hue in hues])
        if key == "dropout_mpc_reached":
            lo, hi = 0.0, 1.0  # a rate: the whole range, so that all ones reads as all ones
        else:
            f = grid[np.isfinite(grid)]
            lo, hi = (f.min(), f.max()) if f.size else (0.0, 1.0)
            if hi - lo <= 1e-12 * max(1.0, abs(hi)):  # one value: a scale around it, not +-10 %
                lo, hi = lo - max(1e-12, 0.01 * abs(lo)), hi + max(1e-12, 0.01 * abs(hi))
        im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=lo, vmax=hi)
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(hues)), [f"{h:g}" for h in hues])
        ax.set_xlabel(a.x)
        ax.set_ylabel(a.hue)
        b = baseline(a, sel, key)
        ax.set_title(label + (f" (neural MPC: {b:.3g})" if np.isfinite(b) else ""), fontsize=10)
        for i in range(len(hues)):
            for j in range(len(xs)):
                if np.isfinite(grid[i, j]):
                    dark = (grid[i, j] - lo) < 0.6 * (hi - lo)  # viridis is dark at its low end
                    ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=7, color="w" if dark else "k")
        fig.colorbar(im, ax=ax)
    fig.suptitle(f"{scenario}: Dropout MPC, seed means")
    fig.savefig(os.path.join(a.dir, f"sweep_{scenario}_heatmaps.png"), dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--x", default="ensemble.M")
    ap.add_argument("--hue", default="ensemble.lambda")
    a = ap.parse_args()
    path = a.dir
    try:
        rows = rundir.sweep_rows(a.dir)  # summary.csv's rows, from the run directories
    except InputError as e:
        sys.exit(f"tool.py plot_sweep: {e}")
    if not rows:
        sys.exit(f"tool.py plot_sweep: {path}: no finished jobs")
    for key in (a.x, a.hue):
        if key not in rows[0]:
            sys.exit(f"tool.py plot_sweep: {path}: no column '{key}' (grid keys: {list(rows[0])[3:]})")
    for scenario in sorted(set(r["scenario"] for r in rows)):
        sel = [r for r in rows if r["scenario"] == scenario]
        xs = sorted(set(num(r[a.x]) for r in sel))
        hues = sorted(set(num(r[a.hue]) for r in sel))
        cells = defaultdict(list)
        for r in sel:
            cells[(num(r[a.x]), num(r[a.hue]))].append(r)

        draw_lines(a, scenario, sel, xs, hues, cells)
        draw_heatmaps(a, scenario, sel, xs, hues, cells)
    print(f"tool.py plot_sweep: figures written to {a.dir}")


if __name__ == "__main__":
    main()
