"""Benchmark: a control step from Python against the same step inside `dropout_mpc run`, and two
controllers stepped in two Python threads against one after the other. Prints a Markdown report.

    python_step.py EXE CONFIG ROUNDS

Part 1, interleaved round by round (round r: seed r, the CLI's run, the same run through dm.run,
and the same closed loop stepped from Python; their trajectories are byte-identical,
tests/python/test_package.py), with ensemble.threads 1 and 2: the per-step times (metrics.json,
timed around Controller::step) against the Python call's wall time (time.perf_counter around
ctrl.step(x)). Each run is the first of a fresh process, as the CLI's always is: dm.run and the
Python loop run in a new `python3` of their own. The same two in this one long-lived process are
reported beside them (with two solver threads, any run after a process's first is slower, C++ or
Python alike). The per-call overhead is the Python call's wall time minus the C++ time of the
same step (the step's step_ms), per call.
Part 2: two controllers (seeds 100 + r and 200 + r, ensemble.threads = 1) each take STEPS steps
of their closed loop; serially, then in two threads, alternating, ROUNDS times.
"""
import json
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
    subprocess.run(
        [
            exe,
            "run",
            "--config",
            config,
            "--seed",
            str(seed),
            "--set",
            'controllers=["dropout_mpc"]',
            "--set",
            f"ensemble.threads={threads}",
            "--out",
            out,
            "--force",
        ],
        check=True,
        capture_output=True,
    )
    return np.array(dm.rundir.metrics(out, "dropout_mpc")["step_time_ms"]["per_step"])


def in_process_step_ms(config, seed, threads, tmp):
    """The same run through dm.run: the C++ closed loop inside this Python process."""
    out = os.path.join(tmp, f"py_{seed}")
    dm.run(
        config,
        out=out,
        force=True,
        plant__seed=seed,
        ensemble__seed=seed,
        ensemble__threads=threads,
        controllers=["dropout_mpc"],
    )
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
        made.append(
            (dm.Controller.from_config(config, controller="dropout_mpc", **kw), dm.Plant.from_config(config, **kw))
        )
    return made


def fmt(t, p=3):
    return f"{t[0]:.{p}f} [{t[1]:.{p}f}, {t[2]:.{p}f}]"


# The run directories of the CLI and of dm.run go to memory (tmpfs) where there is one: on this
# 2-core VM, writing them to disk during the loop costs the 2-thread step about 20 % (the file
# system's work runs on the core the pool's worker needs), which the Python loop, writing nothing,
# does not pay.
RUN_DIRS = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None


def fresh(variant, config, seed, threads, tmp):
    """One variant run as the first controller of a new Python process (this file's --one mode)."""
    r = subprocess.run(
        [sys.executable, os.path.abspath(__file__), "--one", variant, config, str(seed), str(threads), tmp],
        check=True,
        capture_output=True,
        text=True,
    )
    got = [np.array(x) for x in json.loads(r.stdout)]
    return got[0] if variant == "in_process" else (got[0], got[1])


def one(variant, config, seed, threads, tmp):
    """--one: print the variant's per-step times as JSON (for fresh)."""
    if variant == "in_process":
        print(json.dumps([in_process_step_ms(config, int(seed), int(threads), tmp).tolist()]))
    else:
        wall, inner = python_loop(config, int(seed), int(threads))
        print(json.dumps([wall.tolist(), inner.tolist()]))


def part1(exe, config, rounds, threads):
    """Per round: the step medians of the CLI, of dm.run in-process and of the Python loop, and the
    Python calls' overheads. The three run in an order rotated round by round, so that no variant
    always comes first (the first run of a round was measured up to 20 % slower)."""
    rows, overhead_us = [], []
    with tempfile.TemporaryDirectory(dir=RUN_DIRS) as tmp:
        for r in range(rounds):
            variants = {
                "cli": lambda: cli_step_ms(exe, config, r, threads, tmp),
                "in_process": lambda: fresh("in_process", config, r, threads, tmp),
                "python": lambda: fresh("python", config, r, threads, tmp),
                "in_process_here": lambda: in_process_step_ms(config, r, threads, tmp),
                "python_here": lambda: python_loop(config, r, threads),
            }
            got = {v: variants[v]() for v in np.roll(list(variants), r)}  # the order rotated round by round
            c, i, (wall, inner), ih, (wh, _) = (got[k] for k in variants)
            assert len(wall) == len(c) == len(i) == len(ih) == len(wh)  # the same steps
            rows.append((len(c), np.median(c), np.median(i), np.median(wall), np.median(ih), np.median(wh)))
            overhead_us.extend((wall - inner) * 1e3)
    return rows, np.array(overhead_us)


def print_part1(rows, ov, threads):
    print(f"\n### ensemble.threads = {threads}\n")
    print(
        "| round | steps | CLI step median [ms] | `dm.run` in-process [ms] | Python loop [ms] | Python / CLI | "
        "long-lived process: `dm.run` [ms] | Python loop [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r, (n, c, i, w, ih, wh) in enumerate(rows):
        print(f"| {r} | {n} | {c:.3f} | {i:.3f} | {w:.3f} | {w / c:.3f} | {ih:.3f} | {wh:.3f} |")
    ratio = bootstrap_mean([w / c for _, c, _, w, _, _ in rows])
    inproc = bootstrap_mean([i / c for _, c, i, _, _, _ in rows])
    here = bootstrap_mean([wh / c for _, c, _, _, _, wh in rows])
    here_i = bootstrap_mean([ih / c for _, c, _, _, ih, _ in rows])
    print(
        f"\n- Python loop / CLI, each the first run of its process, mean over rounds: **{fmt(ratio)}** (target: at "
        f"most 1.10); `dm.run` in-process / CLI: {fmt(inproc)}."
    )
    print(
        f"- The same in this long-lived process (not its first run): Python loop / CLI {fmt(here)}, `dm.run` / CLI "
        f"{fmt(here_i)}."
    )
    print(
        f"- Per-call overhead (the Python call's wall time minus the C++ time of the same step): median "
        f"**{np.median(ov):.1f} us**, p95 {np.percentile(ov, 95):.1f} us, over {ov.size} calls."
    )


def main():
    if sys.argv[1] == "--one":
        one(*sys.argv[2:7])
        return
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
    print(
        f"Config `{os.path.relpath(config)}`, Dropout MPC; {rounds} rounds (seeds 0-{rounds - 1}) on "
        f"{os.cpu_count()} cores. Brackets: 95 % percentile bootstrap over the rounds (seeded by the values).\n"
    )
    print("## Part 1: a step from Python against the step inside `dropout_mpc run`\n")
    print(
        "Each round runs the same seed five ways, in an order rotated round by round: the CLI; `dm.run` (the C++ "
        "closed loop inside a Python process) and the closed loop stepped from Python (`ctrl.step(x)`, timed around "
        "the call), each as the first run of a new Python process, as the CLI's run is the first of its process; "
        "and those two again inside this long-lived process. With two solver threads a run after a process's first "
        "tends to be slower (the long-lived columns; the C++ loop alone shows it too), so the fresh-process "
        "figures are the binding's cost. The CLI's and `dm.run`'s run directories are written to "
        f"{RUN_DIRS or 'a temporary directory on disk'} (on disk, the file system's work slows the 2-thread step "
        "of the runs that write, and only theirs)."
    )
    for threads, (rows, ov) in parts.items():
        print_part1(rows, ov, threads)
    print("\n## Part 2: two controllers in two Python threads against one after the other\n")
    print(f"Each controller takes {STEPS} steps with `ensemble.threads = 1`.\n")
    print("| round | serial [s] | two threads [s] | ratio |\n|---|---|---|---|")
    for r in range(rounds):
        print(f"| {r} | {serial[r]:.3f} | {parallel[r]:.3f} | {tratio[r]:.3f} |")
    print(
        f"\n- Two threads / serial, mean over rounds: **{fmt(bootstrap_mean(tratio))}** (target: at most 0.6; "
        "0.5 is perfect scaling on 2 cores)."
    )


if __name__ == "__main__":
    main()
