"""Markdown table of a model zoo: fit, bias against the plant, and MC spread.

    /usr/bin/python3 scripts/tool.py zoo [--exe build/dropout_mpc] W.json...

Per weights file:
  - train / test MSE of the full network (its training metadata; its own split);
  - against the plant's noise-free kinematics (unicycle with slip 0.95, 0.9, plant/plant.hpp)
    over the grid x, y in {-2, -1, 0, 1, 2}, theta in 12 steps of 30 degrees, v in
    {-1, -0.5, 0, 0.5, 1}, omega in {-1.5, -0.75, 0, 0.75, 1.5} (7,500 points, the region of the
    scenarios and the MPC's input box): R^2 per output of the full network, the speed gain
    (least-squares slope of the predicted along-track speed on v; the plant: 0.95) and the turn
    gain (slope of the predicted thetadot on omega; the plant: 0.9);
  - the MC spread: the mean over the grid of the population std over 30 masks (`predict
    --samples 30 --seed 0`, the weights file's dropout p), per output;
  - the learning curve's best test epoch against the last (training.history), if recorded.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

SLIP_V, SLIP_W = 0.95, 0.9


def grid():
    rows = []
    for x in (-2, -1, 0, 1, 2):
        for y in (-2, -1, 0, 1, 2):
            for k in range(12):
                th = math.radians(30 * k - 180)
                for v in (-1, -0.5, 0, 0.5, 1):
                    for w in (-1.5, -0.75, 0, 0.75, 1.5):
                        rows.append((x, y, th, v, w))
    return np.array(rows, float)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("weights", nargs="+")
    ap.add_argument("--exe", default="build/dropout_mpc")
    a = ap.parse_args()
    G = grid()
    th, v, w = G[:, 2], G[:, 3], G[:, 4]
    truth = np.stack([SLIP_V * v * np.cos(th), SLIP_V * v * np.sin(th), SLIP_W * w], 1)
    print(
        "| model | train MSE (xdot, ydot, thetadot) | test MSE | R^2 vs plant | speed gain | turn gain | "
        "MC std (xdot, ydot, thetadot) | best test epoch / last |"
    )
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        inp = os.path.join(tmp, "grid.csv")
        with open(inp, "w", newline="") as f:
            wr = csv.writer(f)
            wr.writerow(["x", "y", "theta", "v", "omega"])
            wr.writerows(G.tolist())
        for wf in a.weights:
            out = os.path.join(tmp, "out.csv")
            r = subprocess.run(
                [a.exe, "predict", "--weights", wf, "--input", inp, "--out", out, "--samples", "30", "--seed", "0"],
                capture_output=True,
                text=True,
            )
            if r.returncode != 0:
                sys.exit(f"tool.py zoo: {wf}: predict failed: {r.stderr.strip()}")
            P = np.genfromtxt(out, delimiter=",", names=True)
            full = np.stack([P["xdot"], P["ydot"], P["thetadot"]], 1)
            sd = np.stack([P["std_xdot"], P["std_ydot"], P["std_thetadot"]], 1)
            r2 = 1 - ((full - truth) ** 2).sum(0) / ((truth - truth.mean(0)) ** 2).sum(0)
            along = full[:, 0] * np.cos(th) + full[:, 1] * np.sin(th)
            speed = (along * v).sum() / (v * v).sum()
            turn = (full[:, 2] * w).sum() / (w * w).sum()
            meta = json.load(open(wf)).get("training", {})

            def fmt(xs):
                return ", ".join(f"{x:.4f}" for x in xs)

            hist = meta.get("history")
            if hist:
                t = hist["test_mse"]
                i = int(np.argmin(t))
                he = f"{hist['epoch'][i]} / {hist['epoch'][-1]} (test {t[i]:.4f} -> {t[-1]:.4f}, scaled)"
            else:
                he = "-"
            print(
                f"| {os.path.basename(wf)} | {fmt(meta.get('train_mse', []))} | {fmt(meta.get('test_mse', []))} | "
                f"{fmt(r2)} | {speed:.3f} | {turn:.3f} | {fmt(sd.mean(0))} | {he} |"
            )


if __name__ == "__main__":
    main()
