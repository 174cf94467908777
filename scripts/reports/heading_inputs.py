"""Report of scripts/heading_inputs.sh: the three kinematics maps on the grid and in closed loop.

    /usr/bin/python3 scripts/tool.py heading_inputs results/heading_inputs --elapsed S --seeds 0-4 --commit C

"Near the wrap": a goal with a final heading, or a start with a heading, within 0.3 rad of +-pi.
Unconverged: a member solve (not the full network's) whose status is not "ok" (solves.csv).
Step: the Dropout MPC step time median of each run (metrics.json), then the median over runs.
Intervals: 95 % Wilson (dropout_mpc.stats); the ratio of unconverged shares, an exact conditional
(Clopper-Pearson) interval.
"""
import argparse
import datetime
import math
import os
import subprocess

from dropout_mpc.stats import wilson  # noqa: E402

from dropout_mpc import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's

MODELS = ["raw_theta", "sincos", "body"]


def near_wrap(cfg):
    return any(
        abs(abs(math.remainder(h, 2 * math.pi)) - math.pi) <= 0.3
        for h in (cfg["scenario"]["goal"][2], cfg["scenario"]["start"][2])
    )


def rate_ratio_interval(k1, n1, k2, n2, level=0.95):
    """Exact 95 % interval of the ratio of two rare-event rates k1/n1 : k2/n2, conditional on
    k1 + k2 (Clopper-Pearson on k1 of k1 + k2, turned into a ratio)."""
    from scipy.stats import beta

    k = k1 + k2
    if k == 0:
        return float("nan"), float("nan")
    a = (1 - level) / 2
    plo = beta.ppf(a, k1, k - k1 + 1) if k1 > 0 else 0.0
    phi = beta.ppf(1 - a, k1 + 1, k - k1) if k1 < k else 1.0
    f = n2 / n1
    return (plo / (1 - plo) * f, phi / (1 - phi) * f if phi < 1 else float("inf"))


def median(v):
    v = sorted(v)
    n = len(v)
    return float("nan") if n == 0 else (v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2]))


def closed_loop_rows(out):
    """{(model, near the wrap): counts and step times} over the runs of OUT/runs."""
    rows = {}
    for d in rundir.sweep_runs(f"{out}/runs"):
        cfg = rundir.config(d)
        model = os.path.basename(cfg["model"]["weights"]).removesuffix(".json")
        key = (model, near_wrap(cfg))
        r = rows.setdefault(
            key,
            {
                "runs": 0,
                "reached": {"neural_mpc": 0, "dropout_mpc": 0},
                "solves": 0,
                "unconverged": 0,
                "step": {"neural_mpc": [], "dropout_mpc": []},
            },
        )
        r["runs"] += 1
        for c in ("neural_mpc", "dropout_mpc"):
            m = rundir.metrics(d, c)
            r["reached"][c] += bool(m["reached_goal"])
            r["step"][c].append(m["step_time_ms"]["median"])
        for s in rundir.csv_rows(d, "dropout_mpc", rundir.SOLVES):
            if s["member"] != "nn":
                r["solves"] += 1
                r["unconverged"] += s["status"] != "ok"
    return rows


def print_closed_loop(rows):
    """The closed-loop table per map and goal group, then the near-the-wrap ratios."""
    print("## In closed loop (configs/goal_set.json, converged box_ddp members)\n")
    print(
        "| map | goals | runs | neural MPC reached [95 %] | Dropout MPC reached [95 %] | unconverged member solves "
        "| Dropout step median [ms] | neural step median [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for m in MODELS:
        for wrap in (False, True):
            r = rows.get((m, wrap))
            if not r:
                continue
            n = r["runs"]
            cells = []
            for c in ("neural_mpc", "dropout_mpc"):
                lo, hi = wilson(r["reached"][c], n)
                cells.append(f"{r['reached'][c]}/{n} [{lo:.2f}, {hi:.2f}]")
            share = r["unconverged"] / max(1, r["solves"])
            print(
                f"| {m} | {'near the wrap' if wrap else 'elsewhere'} | {n} | {cells[0]} | {cells[1]} | "
                f"{share:.4f} ({r['unconverged']}/{r['solves']}) | {median(r['step']['dropout_mpc']):.2f} | "
                f"{median(r['step']['neural_mpc']):.2f} |"
            )
    print()
    for m in MODELS:
        a_, b_ = rows.get((m, True)), rows.get((m, False))
        if a_ and b_:
            sa, sb = a_["unconverged"] / max(1, a_["solves"]), b_["unconverged"] / max(1, b_["solves"])
            ratio = sa / sb if sb > 0 else float("inf")
            lo, hi = rate_ratio_interval(a_["unconverged"], a_["solves"], b_["unconverged"], b_["solves"])
            print(
                f"- {m}: unconverged share near the wrap / elsewhere = {ratio:.2f} [{lo:.2f}, {hi:.2f}] (target <= 2); "
                f"Dropout step "
                f"median near the wrap / elsewhere = "
                f"{median(a_['step']['dropout_mpc']) / median(b_['step']['dropout_mpc']):.2f} (target <= 1.5)"
            )


def print_targets(out, target_seeds):
    """The shipped model over the goal set (OUT/targets), with the oracle."""
    rows = rundir.sweep_rows(f"{out}/targets")
    print(f"\n## The shipped model over the goal set (seeds {target_seeds}, with the oracle)\n")
    agg = {}
    for d in rundir.sweep_runs(f"{out}/targets"):
        wrap = near_wrap(rundir.config(d))
        g = agg.setdefault(wrap, {"solves": 0, "unconverged": 0, "step": []})
        g["step"].append(rundir.metrics(d, "dropout_mpc")["step_time_ms"]["median"])
        for s_ in rundir.csv_rows(d, "dropout_mpc", rundir.SOLVES):
            if s_["member"] != "nn":
                g["solves"] += 1
                g["unconverged"] += s_["status"] != "ok"
    if True in agg and False in agg:
        w, e = agg[True], agg[False]
        lo, hi = rate_ratio_interval(w["unconverged"], w["solves"], e["unconverged"], e["solves"])
        ratio = (
            (w["unconverged"] / w["solves"]) / (e["unconverged"] / e["solves"]) if e["unconverged"] else float("inf")
        )
        print(
            f"Unconverged Dropout MPC member solves: near the wrap {w['unconverged']}/{w['solves']}, elsewhere "
            f"{e['unconverged']}/{e['solves']}; ratio {ratio:.2f} [{lo:.2f}, {hi:.2f}] (target <= 2). Dropout MPC "
            f"step median (median over runs) near the wrap {median(w['step']):.2f} ms, elsewhere "
            f"{median(e['step']):.2f} ms: ratio {median(w['step']) / median(e['step']):.2f} (target <= 1.5).\n"
        )
    print("| controller | reached [95 % Wilson] | goals with a miss |")
    print("|---|---|---|")
    for c in ("neural_mpc", "dropout_mpc", "oracle_mpc"):
        k = sum(r[c + "_reached"] == "1" for r in rows)
        lo, hi = wilson(k, len(rows))
        missed = sorted({r["scenario"] for r in rows if r[c + "_reached"] != "1"})
        print(
            f"| {c} | {k}/{len(rows)} = {k / max(1, len(rows)):.3f} [{lo:.3f}, {hi:.3f}] | "
            f"{', '.join(missed) or 'none'} |"
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--elapsed", type=float, default=float("nan"))
    ap.add_argument("--seeds", default="")
    ap.add_argument("--target-seeds", default="")
    ap.add_argument("--commit", required=True, help="the commit line of scripts/stamp.sh")
    a = ap.parse_args()
    exe = "build/dropout_mpc"
    commit = a.commit
    print("# Which heading input? (issue 22)\n")
    print(
        f"`scripts/heading_inputs.sh` (SEEDS={a.seeds}), run {datetime.date.today()} at commit {commit}, "
        f"{a.elapsed / 60:.1f} min on this 2-core machine. The shipped recipe (30 sigmoid units, dropout 0.2 on "
        "them, 600 epochs, seed 0, `data/jackal_sim.csv`) with each kinematics map.\n"
    )
    print("## On the grid (scripts/tool.py zoo: 7,500 points, every heading, the MPC's input box)\n")
    rep = subprocess.run(
        ["/usr/bin/python3", "scripts/tool.py", "zoo", "--exe", exe] + [f"{a.out}/models/{m}.json" for m in MODELS],
        capture_output=True,
        text=True,
        check=True,
    )
    print(rep.stdout)
    print_closed_loop(closed_loop_rows(a.out))
    if os.path.isdir(f"{a.out}/targets"):
        print_targets(a.out, a.target_seeds)


if __name__ == "__main__":
    main()
