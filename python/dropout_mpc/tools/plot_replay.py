"""Draws fit-plant's held-out replays over the logged paths (fit-plant --replay REPLAY.csv).

    /usr/bin/python3 scripts/tool.py plot_replay REPLAY.csv OUT.png [--windows 6]

One panel per window: the logged path (black) and each plant's replay from the same logged pose
under the same logged commands (noise off), up to 3 s, with the start marked. The windows shown
are those with the largest 3 s position error of the slip plant, so the figure shows where the
plants part (the RMS figures over every window are in fit-plant's printout).
"""
import argparse
import csv
import math
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = {"slip": "tab:blue", "bias": "tab:green", "lag": "tab:orange"}


def read(path):
    """{window: {plant: [(t, x_log, y_log, x, y)]}} and each window's segment."""
    windows, segment = defaultdict(lambda: defaultdict(list)), {}
    try:
        with open(path, newline="") as f:
            for line, r in enumerate(csv.DictReader(f), start=2):
                try:
                    w = int(r["window"])
                    windows[w][r["plant"]].append(tuple(float(r[k]) for k in ("t", "x_log", "y_log", "x", "y")))
                    segment[w] = r["segment"]
                except (KeyError, TypeError, ValueError) as e:
                    sys.exit(f"plot_replay: {path}:{line}: expected fit-plant --replay's columns ({e})")
    except OSError as e:
        sys.exit(f"plot_replay: {path}: {e.strerror}")
    if not windows:
        sys.exit(f"plot_replay: {path}: no replay window")
    return windows, segment


def end_error(rows):
    t, xl, yl, x, y = rows[-1]
    return math.hypot(x - xl, y - yl) if t >= 3.0 - 1e-9 else -1.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("replay")
    ap.add_argument("out")
    ap.add_argument("--windows", type=int, default=6)
    a = ap.parse_args()
    windows, segment = read(a.replay)
    ranked = sorted(windows, key=lambda w: -end_error(windows[w].get("slip", [(0, 0, 0, 0, 0)])))[: a.windows]
    cols = min(3, len(ranked))
    rows = math.ceil(len(ranked) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.8 * rows), squeeze=False)
    for ax, w in zip(axes.flat, ranked):
        plants = windows[w]
        first = next(iter(plants.values()))
        # The logged path on top, translucent, so that a replay that follows it does not hide it.
        ax.plot([r[1] for r in first], [r[2] for r in first], color="black", lw=3, alpha=0.4, zorder=3, label="logged")
        for name, pts in plants.items():
            ax.plot(
                [r[3] for r in pts],
                [r[4] for r in pts],
                color=COLORS.get(name, "gray"),
                lw=1.4,
                label=f"{name} plant (3 s error {end_error(pts):.2f} m)" if end_error(pts) >= 0 else f"{name} plant",
            )
        ax.plot(first[0][1], first[0][2], "ko", ms=5)
        ax.set_title(f"window {w} (segment {segment[w]})", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=1, frameon=False)
    for ax in list(axes.flat)[len(ranked) :]:
        ax.axis("off")
    fig.suptitle("Held-out replays under the logged commands (noise off), up to 3 s", fontsize=11)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110, bbox_inches="tight")
    print(f"plot_replay: wrote {a.out} ({len(ranked)} of {len(windows)} windows)")


if __name__ == "__main__":
    main()
