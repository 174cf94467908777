#!/usr/bin/env python3
"""The obstacle study's report (issue 25), from the sweeps of scripts/study_obstacles.sh.

    tool.py study_obstacles RUNS OUT [--elapsed S] [--commit C]

Reads RUNS/{zoo,oracle,scaling}/summary.csv and writes OUT/summary.csv (one row per run and
controller), OUT/report.md and OUT/outcomes.png. Success is reaching the goal within the time
limit without contact (a contact ends the run), so success and collision exclude each other.
"""
import argparse
import csv
import datetime
import math
import os

import numpy as np

from dropout_mpc.stats import bootstrap_mean, sign_test, wilson  # noqa: E402

from dropout_mpc import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's

CTRLS = ["neural_mpc", "dropout_mpc", "cautious_dropout_mpc", "scenario_mpc"]
METRICS = [
    "reached",
    "collided",
    "contact_time",
    "min_clearance",
    "time_to_goal",
    "step_median_ms",
    "step_p95_ms",
    "max_obstacle_violation",
]


def model_name(weights):
    base = os.path.splitext(os.path.basename(weights))[0]
    return "shipped" if base == "jackal_mlp" else base


def num(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def load(sweep, ctrls, model_key="model.weights"):
    """The sweep's jobs per controller, from summary.csv's rows (rundir.sweep_rows)."""
    runs = []
    for row in rundir.sweep_rows(sweep):
        for c in ctrls:
            if c + "_reached" not in row or math.isnan(num(row[c + "_reached"])):
                continue
            r = {
                "scenario": row["scenario"],
                "seed": int(row["seed"]),
                "ctrl": c,
                "model": model_name(row[model_key]) if model_key in row else "-",
                "M": row.get("ensemble.M", ""),
            }
            for m in METRICS:
                r[m] = num(row[c + "_" + m])
            r["reached"] = bool(r["reached"])
            r["collided"] = bool(r["collided"])
            runs.append(r)
    return runs


def fmt(x, p=3):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{p}f}"


def rate_text(k, n):
    if n == 0:
        return "-"
    lo, hi = wilson(k, n)
    return f"{k}/{n} = {k / n:.2f} [{lo:.2f}, {hi:.2f}]"


def ci_text(t, p=3):
    m, lo, hi = t
    return f"{m:+.{p}f} [{lo:+.{p}f}, {hi:+.{p}f}]" if not math.isnan(m) else "-"


def median(v):
    v = [x for x in v if not math.isnan(x)]
    return float(np.median(v)) if v else math.nan


def paired(a_runs, b_runs, key, rng):
    """Paired differences a - b of the 0/1 outcome `key` over (model, scenario, seed)."""
    b = {(r["model"], r["scenario"], r["seed"]): r for r in b_runs}
    ps = [(r, b[(r["model"], r["scenario"], r["seed"])]) for r in a_runs if (r["model"], r["scenario"], r["seed"]) in b]
    d = [float(x[key]) - float(y[key]) for x, y in ps]
    wins, losses = sum(v > 0 for v in d), sum(v < 0 for v in d)
    by_scen = {}
    for (x, _), v in zip(ps, d):
        by_scen.setdefault(x["scenario"], []).append(v)
    scen = {s: float(np.mean(v)) for s, v in sorted(by_scen.items())}
    sp, sn = sum(v > 0 for v in scen.values()), sum(v < 0 for v in scen.values())
    return {
        "n": len(ps),
        "mean": bootstrap_mean(d, rng),
        "pos": wins,
        "neg": losses,
        "p_sign": sign_test(wins, losses),
        "by_scenario": scen,
        "scen_pos": sp,
        "scen_neg": sn,
        "p_sign_scen": sign_test(sp, sn),
    }


def verdict(t, word_less, word_more):
    m, lo, hi = t
    if math.isnan(m):
        return "not measured"
    if hi < 0:
        return word_less
    if lo > 0:
        return word_more
    return "no difference shown (the interval includes 0)"


def write_summary(out, zoo, oracle):
    """OUT/summary.csv: one row per run and controller."""
    with open(os.path.join(out, "summary.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["model", "scenario", "seed", "controller"] + METRICS)
        for r in zoo + oracle:
            w.writerow(
                [r["model"], r["scenario"], r["seed"], r["ctrl"]]
                + [int(r[m]) if m in ("reached", "collided") else repr(r[m]) for m in METRICS]
            )


def header_section(p, elapsed, commit, models, scenarios, seeds):
    p.append("# Obstacle study: does the ensemble's spread pay where a wrong prediction costs a collision?\n")
    p.append(
        f"Regenerate with `scripts/study_obstacles.sh` ({fmt(elapsed / 60, 1)} min on this machine). "
        f"Date {datetime.date.today().isoformat()}, commit {commit}.\n"
    )
    p.append(
        f"Models: {', '.join(models)} (`data/jackal_mlp.json` and `data/zoo/`). Scenarios "
        f"(`configs/obstacles/`): {', '.join(scenarios)}. Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}), paired: "
        "every controller of a (model, scenario, seed) sees the same plant noise and the same dropout masks. "
        "Every MPC keeps its predicted footprints `mpc.obstacle_margin` = 0.05 m clear of every obstacle "
        "(box_ddp by its augmented Lagrangian, SLSQP by constraints); the cautious controller adds k sigma_k "
        "(k = 2); scenario MPC solves one input sequence for all M = 10 members with SLSQP under the default "
        "budget of 15 evaluations (the member solves are converged box_ddp). 10 s per run, one solver thread "
        "per run. Success: the goal within tolerance, no contact (a contact ends the run). "
        "Intervals: 95 % Wilson for rates, 95 % percentile bootstrap (2000 resamples) for paired means.\n"
    )


def model_section(p, zoo, oracle, models, seeds):
    """Per model and controller: success, collisions, clearance, time and step; the oracle's target."""
    p.append("## Per model and controller\n")
    p.append(
        "min clearance: median over runs of each run's smallest clearance [m] (negative: contact); time to goal: "
        "median over successes [s]; step: median over runs of each run's median and p95 step time [ms].\n"
    )
    p.append("| model | controller | success | collisions | min clearance | time to goal | step median | step p95 |")
    p.append("|---|---|---|---|---|---|---|---|")
    for m in models:
        for c in CTRLS:
            rs = [r for r in zoo if r["model"] == m and r["ctrl"] == c]
            if not rs:
                continue
            k = sum(r["reached"] and not r["collided"] for r in rs)
            kc = sum(r["collided"] for r in rs)
            p.append(
                f"| {m} | {c} | {rate_text(k, len(rs))} | {rate_text(kc, len(rs))} | "
                f"{fmt(median([r['min_clearance'] for r in rs]))} | "
                f"{fmt(median([r['time_to_goal'] for r in rs if r['reached']]), 2)} | "
                f"{fmt(median([r['step_median_ms'] for r in rs]), 2)} | "
                f"{fmt(median([r['step_p95_ms'] for r in rs]), 2)} |"
            )
    rs = oracle
    p.append(
        f"| (plant's model) | oracle_mpc | {rate_text(sum(r['reached'] and not r['collided'] for r in rs), len(rs))} | "
        f"{rate_text(sum(r['collided'] for r in rs), len(rs))} | {fmt(median([r['min_clearance'] for r in rs]))} | "
        f"{fmt(median([r['time_to_goal'] for r in rs if r['reached']]), 2)} | "
        f"{fmt(median([r['step_median_ms'] for r in rs]), 2)} | {fmt(median([r['step_p95_ms'] for r in rs]), 2)} |"
    )
    n_or_coll = sum(r["collided"] for r in oracle)
    p.append(
        f"\nOracle target (0 collisions over the obstacle set x {len(seeds)} seeds): "
        f"{n_or_coll} collisions in {len(oracle)} runs — {'met' if n_or_coll == 0 else 'NOT met'}.\n"
    )


def scenario_section(p, zoo, oracle, scenarios):
    p.append("## By scenario (pooled over the models)\n")
    p.append(
        "| scenario | " + " | ".join(f"{c} success / collisions" for c in CTRLS) + " | oracle success / collisions |"
    )
    p.append("|---|" + "---|" * (len(CTRLS) + 1))
    for s in scenarios:
        cells = []
        for c in CTRLS + ["oracle_mpc"]:
            rs = [r for r in (oracle if c == "oracle_mpc" else zoo) if r["scenario"] == s and r["ctrl"] == c]
            n = len(rs)
            cells.append(
                f"{sum(r['reached'] and not r['collided'] for r in rs) / n:.2f} / "
                f"{sum(r['collided'] for r in rs) / n:.2f}"
                if n
                else "-"
            )
        p.append(f"| {s} | " + " | ".join(cells) + " |")
    p.append("")


def paired_section(p, zoo, models, scenarios, rng):
    """The paired differences against neural MPC; returns the all-model tests by (controller, outcome)."""
    p.append("## Paired differences against neural MPC\n")
    p.append(
        "Per (model, scenario, seed): the controller's outcome minus neural MPC's on the same noise and masks. "
        "Mean over pairs with its bootstrap interval, the pairs where it is better / worse with an exact sign "
        "test, and, because the seeds of one scenario are far from independent, the same by scenario (mean "
        "per scenario, scenarios better / worse, sign test over the 6 scenarios).\n"
    )
    neural = [r for r in zoo if r["ctrl"] == "neural_mpc"]
    headline = {}
    for key, label, less, more in [
        ("collided", "collision", "lowers collisions", "raises collisions"),
        ("success", "success", "lowers success", "raises success"),
    ]:
        p.append(f"### {label}\n")
        p.append(
            "| controller | models | pairs | mean difference | more / fewer | sign test p | scenarios more / "
            "fewer (p) | reading |"
        )
        p.append("|---|---|---|---|---|---|---|---|")
        for c in CTRLS[1:]:
            for m in ["all"] + models:
                a_r = [
                    dict(r, success=r["reached"] and not r["collided"])
                    for r in zoo
                    if r["ctrl"] == c and (m == "all" or r["model"] == m)
                ]
                b_r = [
                    dict(r, success=r["reached"] and not r["collided"]) for r in neural if m == "all" or r["model"] == m
                ]
                t = paired(a_r, b_r, key, rng)
                if m == "all":
                    headline[(c, key)] = t
                p.append(
                    f"| {c} | {m} | {t['n']} | {ci_text(t['mean'])} | {t['pos']} / {t['neg']} | "
                    f"{fmt(t['p_sign'], 3)} | {t['scen_pos']} / {t['scen_neg']} ({fmt(t['p_sign_scen'], 2)}) | "
                    f"{verdict(t['mean'], less, more) if m == 'all' else ''} |"
                )
        p.append("")
    p.append("### By scenario (all models): mean collision difference against neural MPC\n")
    p.append("| controller | " + " | ".join(scenarios) + " |")
    p.append("|---|" + "---|" * len(scenarios))
    for c in CTRLS[1:]:
        t = headline[(c, "collided")]
        p.append(f"| {c} | " + " | ".join(f"{t['by_scenario'].get(s, math.nan):+.3f}" for s in scenarios) + " |")
    p.append("")
    return headline


def compute_section(p, zoo, oracle, scaling, rng):
    p.append("## Compute per step\n")
    p.append(
        "Each run's median and p95 step time, one solver thread, then the median over the runs of the zoo "
        "sweep (all models and scenarios). The cautious controller's overhead: per (model, scenario, seed), "
        "its run's median step time over Dropout MPC's, the median of those ratios with a bootstrap interval.\n"
    )
    p.append("| controller | runs | step median [ms] | step p95 [ms] |")
    p.append("|---|---|---|---|")
    for c in CTRLS:
        rs = [r for r in zoo if r["ctrl"] == c]
        p.append(
            f"| {c} | {len(rs)} | {fmt(median([r['step_median_ms'] for r in rs]), 2)} | "
            f"{fmt(median([r['step_p95_ms'] for r in rs]), 2)} |"
        )
    p.append(
        f"| oracle_mpc | {len(oracle)} | {fmt(median([r['step_median_ms'] for r in oracle]), 2)} | "
        f"{fmt(median([r['step_p95_ms'] for r in oracle]), 2)} |"
    )
    dro = {(r["model"], r["scenario"], r["seed"]): r for r in zoo if r["ctrl"] == "dropout_mpc"}
    ratios = [
        r["step_median_ms"] / dro[k]["step_median_ms"]
        for r in zoo
        if r["ctrl"] == "cautious_dropout_mpc"
        for k in [(r["model"], r["scenario"], r["seed"])]
        if k in dro and dro[k]["step_median_ms"] > 0
    ]
    if ratios:
        v = np.asarray(ratios)
        idx = rng.integers(0, v.size, size=(2000, v.size))
        med = np.median(v[idx], axis=1)
        p.append(
            f"\nCautious over Dropout MPC, median step time: {np.median(v):.2f}x "
            f"[{np.percentile(med, 2.5):.2f}, {np.percentile(med, 97.5):.2f}] over {v.size} paired runs "
            "(the margins' M rollouts, and the tighter problems' extra augmented-Lagrangian iterations).\n"
        )
    if scaling:
        p.append("### Scenario MPC against M (shipped model, seeds 0-2)\n")
        p.append(
            "Median over seeds of each run's median step time [ms]. Scenario MPC evaluates M rollouts per SLSQP "
            "evaluation and carries M x N x (obstacles) constraint rows; Dropout MPC solves M + 1 box_ddp "
            "problems.\n"
        )
        Ms = sorted(set(int(r["M"]) for r in scaling))
        p.append("| scenario | controller | " + " | ".join(f"M = {m}" for m in Ms) + " |")
        p.append("|---|---|" + "---|" * len(Ms))
        for s in sorted(set(r["scenario"] for r in scaling)):
            for c in ["dropout_mpc", "scenario_mpc"]:
                cells = [
                    fmt(
                        median(
                            [
                                r["step_median_ms"]
                                for r in scaling
                                if r["scenario"] == s and r["ctrl"] == c and int(r["M"]) == m
                            ]
                        ),
                        2,
                    )
                    for m in Ms
                ]
                p.append(f"| {s} | {c} | " + " | ".join(cells) + " |")
        p.append("")


def violation_section(p, runs):
    p.append("## How far from feasible the solves end\n")
    p.append(
        "Every solve of the zoo sweep (solves.csv's obstacle_violation: max(0, max g) over the solve's "
        "obstacle rows, g counting the 0.05 m margin and the cautious margins). Within the margin (<= 0.05 m) "
        "the predicted footprint still clears the obstacle itself; the rows beyond obstacle_tol are mostly "
        "infeasible problems (the plant's noise has put the robot inside the margin, where knot 1 cannot leave "
        "it, or the cautious margins are wider than the free space).\n"
    )
    p.append("| controller | solves | <= 1e-3 m | <= 0.05 m | p99 [m] | max [m] |")
    p.append("|---|---|---|---|---|---|")
    for c in CTRLS + ["oracle_mpc"]:
        v = solve_violations(os.path.join(runs, "oracle" if c == "oracle_mpc" else "zoo"), c)
        if v.size:
            p.append(
                f"| {c} | {v.size} | {np.mean(v <= 1e-3):.4f} | {np.mean(v <= 0.05):.4f} | "
                f"{np.percentile(v, 99):.4f} | {v.max():.3f} |"
            )
    p.append("")


def reading_section(p, headline):
    p.append("## Reading\n")
    for c in CTRLS[1:]:
        tc, ts = headline[(c, "collided")], headline[(c, "success")]
        p.append(
            f"- {c} against neural MPC over {tc['n']} pairs: collisions {ci_text(tc['mean'])} "
            f"({verdict(tc['mean'], 'lowers collisions', 'raises collisions')}; by scenario "
            f"{tc['scen_pos']} more / {tc['scen_neg']} fewer), success {ci_text(ts['mean'])} "
            f"({verdict(ts['mean'], 'lowers success', 'raises success')})."
        )
    p.append("")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs")
    ap.add_argument("out")
    ap.add_argument("--elapsed", type=float, default=math.nan)
    ap.add_argument("--commit", default="?")
    a = ap.parse_args()
    rng = np.random.default_rng(25)
    zoo = load(os.path.join(a.runs, "zoo"), CTRLS)
    oracle = load(os.path.join(a.runs, "oracle"), ["oracle_mpc"])
    scaling_dir = os.path.join(a.runs, "scaling")
    scaling = load(scaling_dir, ["dropout_mpc", "scenario_mpc"]) if os.path.isdir(scaling_dir) else []
    os.makedirs(a.out, exist_ok=True)
    write_summary(a.out, zoo, oracle)
    models = list(dict.fromkeys(r["model"] for r in zoo))
    scenarios = sorted(set(r["scenario"] for r in zoo + oracle))
    seeds = sorted(set(r["seed"] for r in zoo + oracle))
    p = []
    header_section(p, a.elapsed, a.commit, models, scenarios, seeds)
    model_section(p, zoo, oracle, models, seeds)
    scenario_section(p, zoo, oracle, scenarios)
    headline = paired_section(p, zoo, models, scenarios, rng)
    compute_section(p, zoo, oracle, scaling, rng)
    violation_section(p, a.runs)
    reading_section(p, headline)
    with open(os.path.join(a.out, "report.md"), "w") as f:
        f.write("\n".join(p) + "\n")
    figure(zoo, oracle, models, os.path.join(a.out, "outcomes.png"))
    print("\n".join(p))


def solve_violations(sweep_dir, ctrl):
    """obstacle_violation of every solve of `ctrl` in a sweep's run directories."""
    out = []
    for run in rundir.sweep_runs(sweep_dir):
        if ctrl in rundir.controllers(run):
            out.extend(float(r["obstacle_violation"]) for r in rundir.csv_rows(run, ctrl, rundir.SOLVES))
    return np.asarray(out)


def figure(zoo, oracle, models, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    width = 0.8 / len(CTRLS)
    x = np.arange(len(models))
    for ax, (what, f) in zip(
        axes, [("success", lambda r: r["reached"] and not r["collided"]), ("collisions", lambda r: r["collided"])]
    ):
        for i, c in enumerate(CTRLS):
            vals, lo, hi = [], [], []
            for m in models:
                rs = [r for r in zoo if r["model"] == m and r["ctrl"] == c]
                k, n = sum(bool(f(r)) for r in rs), len(rs)
                w = wilson(k, n)
                vals.append(k / n if n else math.nan)
                lo.append(max(0.0, k / n - w[0]) if n else 0)  # rounding can make a bound cross the rate
                hi.append(max(0.0, w[1] - k / n) if n else 0)
            ax.bar(x + (i - 1.5) * width, vals, width, yerr=[lo, hi], capsize=2, label=c)
        if oracle:
            k = sum(bool(f(r)) for r in oracle)
            ax.axhline(k / len(oracle), color="k", lw=0.8, ls="--", label="oracle_mpc")
        ax.set_xticks(x)
        ax.set_xticklabels(models, rotation=30, ha="right")
        ax.set_title(f"{what} over the obstacle set (95 % Wilson)")
        ax.set_ylim(0, 1.05)
    axes[0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
