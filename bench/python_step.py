"""Benchmark: a control step from Python against the same step inside `dropout_mpc run`, and two
controllers stepped in two Python threads against one after the other. Prints a Markdown report.

    python_step.py EXE CONFIG ROUNDS

Part 1, interleaved round by round (round r: seed r, the CLI's run, the same run through dm.run
in this process, then the same closed loop stepped from Python; their trajectories are
byte-identical, tests/python/test_package.py), with ensemble.threads 1 and 2: the per-step times
(metrics.json, timed around Controller::step) against the Python call's wall time
(time.perf_counter around ctrl.step(x)). The per-call overhead is the Python call's
wall time minus the C++ time of the same step (the step's step_ms), per call.
Part 2: two controllers (seeds 100 + r and 200 + r, ensemble.threads = 1) each take STEPS steps
of their closed loop; serially, then in two threads, alternating, ROUNDS times.
"""
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import dropout_mpc as dm
from dropout_mpc.stats import bootstrap_mean

STEPS = 40


def cli_step_ms(exe, config, seed, threads, tmp):
    out = os.path.join(tmp, f"cli_{seed}")
    subprocess.run([exe, "run", "--config", config, "--seed", str(seed), "--set", 'controllers=["dropout_mpc"]',
                    "--set", f"ensemble.threads={threads}", "--out", out, "--force"], check=True, capture_output=True)
    return np.array(dm.rundir.metrics(out, "dropout_mpc")["step_time_ms"]["per_step"])


def in_process_step_ms(config, seed, threads, tmp):
    """The same run through dm.run: the C++ closed loop inside this Python process."""
    out = os.path.join(tmp, f"py_{seed}")
    dm.run(config, out=out, force=True, plant__seed=seed, ensemble__seed=seed, ensemble__threads=threads,
           controllers=["dropout_mpc"])
    return np.array(dm.rundir.metrics(out, "dropout_mpc")["step_time_ms"]["per_step"])


def python_loop(config, seed, threads):
    """run's closed loop stepped from Python: (wall ms per call, C++ ms per call)."""
    kw = dict(plant__seed=seed, ensemble__seed=seed, ensemble__threads=threads)
    ctrl = dm.Controller.from_config(config, controller="dropout_mpc", **kw)
    plant = dm.Plant.from_config(config, **kw)
    limit = int(ctrl.max_time / ctrl.period + 1e-9)
    wall, inner, x = [], [], plant.state
    for _ in range(limit):
        if dm.pose_distance(x, ctrl.goal) <= ctrl.tolerance:
            break
        t0 = time.perf_counter()
        out = ctrl.step(x)
        wall.append((time.perf_counter() - t0) * 1e3)
        inner.append(out["step_ms"])
        x = plant.step(out["u"])
        if plant.collided:
            break
    return np.array(wall), np.array(inner)


def steps(ctrl, plant, n):
    x = plant.state
    for _ in range(n):
        x = plant.step(ctrl.step_input(x))


def pair(config, r):
    made = []
    for seed in (100 + r, 200 + r):
        kw = dict(plant__seed=seed, ensemble__seed=seed, ensemble__threads=1)
        made.append((dm.Controller.from_config(config, controller="dropout_mpc", **kw),
                     dm.Plant.from_config(config, **kw)))
    return made


def fmt(t, p=3):
    return f"{t[0]:.{p}f} [{t[1]:.{p}f}, {t[2]:.{p}f}]"


def part1(exe, config, rounds, threads):
    """Per round: the step medians of the CLI, of dm.run in-process and of the Python loop, and the
    Python calls' overheads."""
    rows, overhead_us = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            c = cli_step_ms(exe, config, r, threads, tmp)
            i = in_process_step_ms(config, r, threads, tmp)
            wall, inner = python_loop(config, r, threads)
            assert len(wall) == len(c) == len(i), (len(wall), len(c), len(i))  # the same steps
            rows.append((len(c), np.median(c), np.median(i), np.median(wall)))
            overhead_us.extend((wall - inner) * 1e3)
    return rows, np.array(overhead_us)


def print_part1(rows, ov, threads):
    print(f"\n### ensemble.threads = {threads}\n")
    print("| round | steps | CLI step median [ms] | `dm.run` in-process [ms] | Python loop [ms] | Python / CLI |")
    print("|---|---|---|---|---|---|")
    for r, (n, c, i, w) in enumerate(rows):
        print(f"| {r} | {n} | {c:.3f} | {i:.3f} | {w:.3f} | {w / c:.3f} |")
    ratio = bootstrap_mean([w / c for _, c, _, w in rows])
    inproc = bootstrap_mean([i / c for _, c, i, _ in rows])
    print(f"\n- Python loop / CLI, mean over rounds: **{fmt(ratio)}** (target: at most 1.10); `dm.run` in-process / "
          f"CLI: {fmt(inproc)}.")
    print(f"- Per-call overhead (the Python call's wall time minus the C++ time of the same step): median "
          f"**{np.median(ov):.1f} us**, p95 {np.percentile(ov, 95):.1f} us, over {ov.size} calls.")


def main():
    exe, config, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
    parts = {threads: part1(exe, config, rounds, threads) for threads in (1, 2)}
    serial, parallel, tratio = [], [], []
    for r in range(rounds):
        (a, pa), (b, pb) = pair(config, r)
        t0 = time.perf_counter()
        steps(a, pa, STEPS)
        steps(b, pb, STEPS)
        s = time.perf_counter() - t0
        (a, pa), (b, pb) = pair(config, r)
        ths = [threading.Thread(target=steps, args=(a, pa, STEPS)), threading.Thread(target=steps, args=(b, pb, STEPS))]
        t0 = time.perf_counter()
        for t in ths:
            t.start()
        for t in ths:
            t.join()
        p = time.perf_counter() - t0
        serial.append(s)
        parallel.append(p)
        tratio.append(p / s)
    print(f"Config `{os.path.relpath(config)}`, Dropout MPC; {rounds} rounds (seeds 0-{rounds - 1}) on "
          f"{os.cpu_count()} cores. Brackets: 95 % percentile bootstrap over the rounds (seeded by the values).\n")
    print("## Part 1: a step from Python against the step inside `dropout_mpc run`\n")
    print("Each round runs the same seed three ways, one after the other: the CLI, `dm.run` (the C++ closed loop "
          "inside this Python process) and the closed loop stepped from Python (`ctrl.step(x)`, timed around the "
          "call).")
    for threads, (rows, ov) in parts.items():
        print_part1(rows, ov, threads)
    print("\n## Part 2: two controllers in two Python threads against one after the other\n")
    print(f"Each controller takes {STEPS} steps with `ensemble.threads = 1`.\n")
    print("| round | serial [s] | two threads [s] | ratio |\n|---|---|---|---|")
    for r in range(rounds):
        print(f"| {r} | {serial[r]:.3f} | {parallel[r]:.3f} | {tratio[r]:.3f} |")
    print(f"\n- Two threads / serial, mean over rounds: **{fmt(bootstrap_mean(tratio))}** (target: at most 0.6; "
          "0.5 is perfect scaling on 2 cores).")


if __name__ == "__main__":
    main()
