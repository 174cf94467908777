"""The report of scripts/convergence.sh: are the shipped configs' member solves converged?

    tool.py convergence OUT STAMP_LINE
"""
import collections
import csv
import glob
import json
import os
import statistics
import sys

from dropout_mpc import stats
from dropout_mpc.rundir import AUDIT, METRICS, SUMMARY, SOLVES


def runs(out, sub="runs"):
    """{(config, model): [run directories]} under OUT/SUB in the order of the configs' names."""
    by = collections.defaultdict(list)
    for d in sorted(glob.glob(f"{out}/{sub}/**/seed=*", recursive=True)):
        if not os.path.exists(os.path.join(d, SUMMARY)):
            continue
        name = os.path.relpath(os.path.dirname(d), f"{out}/{sub}")
        config, _, model = name.partition("@")
        by[(config, model or "shipped")].append(d)
    return by


def controller_rows(dirs):
    """Per controller: pooled solve counts, the seeds' shares, solver, budget, audit gaps, step medians."""
    rows = collections.OrderedDict()
    for d in dirs:
        s = json.load(open(os.path.join(d, SUMMARY)))
        for c, e in s["controllers"].items():
            r = rows.setdefault(
                c,
                {
                    "ok": 0,
                    "total": 0,
                    "shares": [],
                    "by": collections.Counter(),
                    "med": [],
                    "p95": [],
                    "pmed": [],
                    "p95p": [],
                    "step": [],
                    "reached": 0,
                    "runs": 0,
                    "solver": e.get("solver", {}),
                },
            )
            with open(os.path.join(d, c, SOLVES), newline="") as f:
                st = collections.Counter(row["status"] for row in csv.DictReader(f))
            n = sum(st.values())
            r["ok"] += st["ok"]
            r["total"] += n
            r["by"].update(st)
            r["shares"].append(st["ok"] / n if n else float("nan"))
            r["reached"] += bool(e["reached_goal"])
            r["runs"] += 1
            r["step"].append(json.load(open(os.path.join(d, c, METRICS)))["step_time_ms"]["median"])
            a = os.path.join(d, c, AUDIT)
            if os.path.exists(a):
                aj = json.load(open(a))
                r["med"].append(aj["median_rel_gap"])
                r["p95"].append(aj["p95_rel_gap"])
                r["pmed"].append(aj["median_rel_gap_polish"])
                r["p95p"].append(aj["p95_rel_gap_polish"])
    return rows


def g(v):
    return f"{statistics.median(v):.1e}" if v else "-"


def header(stamp_line):
    print("# Are the member solves converged? (issue 47)\n")
    print(stamp_line + "\n")
    print(
        "Each config with its own controllers at each seed; `audit --every 5 --restarts 0` of every run. "
        "converged: status `ok`, the solver's own first-order test met (box_ddp: the projected gradient, or with "
        "rate limits the KKT residual; SLSQP: NLopt's tolerances). Share: pooled over the seeds' solves, then the "
        "seeds' range. Gaps (each run's median and p95 over its audited solves, then the median over the runs): "
        "`polish`, how much tight solvers started from the run's own solution lower its cost, which is about 0 "
        "exactly when the solve converged where it stopped; `local`, the gap to tight solvers from the run's own "
        "start, which also counts another valley that they find from there (so a converged solve can read 1e-2: "
        "not a test of convergence). The models: `shipped` is the config's own weights file (the Warthog's is the "
        "velocity-state "
        "data/warthog_velocity_mlp.json since issue 50, softplus); `kinematic` is data/warthog_mlp.json (softplus "
        "since issue 47, the Warthog configs' model until issue 50); `relu` (shipped before issue 47) and `tanh` are "
        "its recipe (configs/train_warthog.json, its data and seed) with that activation; own_robot runs the "
        "walk-through's model (configs/train_own.json, tanh) "
        "on its fitted plant.\n"
    )


def table(by):
    """One row per config, model and controller; returns the converged shares and polish p95s of
    the solves run to convergence."""
    print(
        "| config | model | controller | solver (budget) | runs reached | converged share (seeds' range) | "
        "not converged by status | polish gap median / p95 | local gap median / p95 | step median [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    worst, polish = [], []
    for (config, model), dirs in by.items():
        for c, r in controller_rows(dirs).items():
            budget = r["solver"].get("budget_evaluations")
            solver = r["solver"].get("method", "?") + (f" ({budget})" if budget else "")
            share = r["ok"] / r["total"] if r["total"] else float("nan")
            rest = ", ".join(f"{k} {v}" for k, v in sorted(r["by"].items()) if k != "ok") or "-"
            print(
                f"| {config} | {model} | {c} | {solver} | {r['reached']}/{r['runs']} | {share:.4f} "
                f"({min(r['shares']):.3f}-{max(r['shares']):.3f}) | {rest} | {g(r['pmed'])} / {g(r['p95p'])} | "
                f"{g(r['med'])} / {g(r['p95'])} | "
                f"{statistics.median(r['step']):.2f} |"
            )
            if not budget:
                worst.append((share, config, model, c))
                if r["p95p"]:
                    polish.append((statistics.median(r["p95p"]), config, model, c))
    return worst, polish


def below_targets(worst, polish):
    print()
    below = sorted(w for w in worst if w[0] < 0.99)
    print(
        f"Solves run to convergence (box_ddp) below 99 % converged: {len(below)} of {len(worst)} config, model and "
        "controller rows"
        + (": " + "; ".join(f"{c} / {m} / {k} {s:.3f}" for s, c, m, k in below) if below else "")
        + "."
    )
    over = sorted((p for p in polish if p[0] > 1e-6), reverse=True)
    print(
        f"Polish p95 above 1e-6: {len(over)} of {len(polish)} rows"
        + (": " + "; ".join(f"{c} / {m} / {k} {p:.1e}" for p, c, m, k in over) if over else "")
        + ".\n"
    )


def step_target(by):
    """The step target: Dropout MPC on warthog_point_goal against point_goal, seed by seed (the
    step runs, unaudited, over more seeds than the table's)."""

    def steps(config, model):
        return {
            os.path.basename(d): json.load(open(os.path.join(d, "dropout_mpc", METRICS)))["step_time_ms"]["median"]
            for d in by.get((config, model), [])
        }

    base = steps("point_goal", "shipped")
    if base:
        print(
            "Dropout MPC's step median on warthog_point_goal over point_goal's, paired by seed (target: at most "
            "2x): the ratio of the means over the seeds with its 95 % paired bootstrap interval. These runs are "
            "their own (`step_runs/`, seeds STEP_SEEDS), unaudited, one after another: the table's three seeds "
            "alone read 1.8-2.0x in two runs of this script where ten read 2.5-2.7x.\n"
        )
        print("| warthog_point_goal model | seeds | point_goal step [ms] | warthog step [ms] | ratio [95 % interval] |")
        print("|---|---|---|---|---|")
        for model in ("shipped", "kinematic", "relu", "tanh"):
            w = steps("warthog_point_goal", model)
            seeds = sorted(set(w) & set(base))
            if not seeds:
                continue
            a, b = [base[s] for s in seeds], [w[s] for s in seeds]
            r, lo, hi = stats.bootstrap_ratio_of_means(a, b)
            print(
                f"| {model} | {len(seeds)} | {statistics.mean(a):.2f} | {statistics.mean(b):.2f} | "
                f"{r:.2f}x [{lo:.2f}, {hi:.2f}] |"
            )


def main():
    out, stamp_line = sys.argv[1], sys.argv[2]
    by = runs(out)
    header(stamp_line)
    below_targets(*table(by))
    step_target(runs(out, "step_runs"))


if __name__ == "__main__":
    main()
