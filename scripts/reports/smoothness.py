#!/usr/bin/env python3
"""The smoothness study's report (issue 36): input total variation, success, time to goal and the
share of inputs outside the model's range, before and after the input-rate terms, per seed pairs.

  scripts/tool.py smoothness RESULTS_DIR     (written by scripts/smoothness_study.sh)

RESULTS_DIR/runs/<variant> are sweeps; each variant is one setting of the rate and bound keys
over the same scenarios and seeds, so runs pair by (scenario, seed).
"""
import glob
import json
import os
import statistics
import sys

from dropout_mpc import rundir  # noqa: E402
from dropout_mpc.stats import bootstrap_mean, bootstrap_ratio_of_means, wilson  # noqa: E402

CONTROLLERS = ("neural_mpc", "dropout_mpc")


def load(sweep):
    """(scenario, seed) -> summary.json of each complete run of a sweep."""
    out = {}
    for run in rundir.sweep_runs(sweep):
        cfg = rundir.config(run)
        out[(cfg["scenario"]["name"], cfg["plant"]["seed"])] = rundir.summary(run)
    return out


def tv(c):
    s = c["smoothness"]["input_tv"]
    return s["v"] + s["omega"]


def cell(runs, scenario, ctrl):
    rs = [s["controllers"][ctrl] for (sc, _), s in sorted(runs.items()) if sc == scenario and ctrl in s["controllers"]]
    return rs


def fmt_ci(m, lo, hi, p=2):
    return f"{m:.{p}f} [{lo:.{p}f}, {hi:.{p}f}]"


def pairs(a, b, scenario, ctrl, f, both_reached=False):
    """(f before, f after) per seed over the seeds both variants ran (and, if asked, both reached)."""
    out = []
    for (sc, seed), sa in sorted(a.items()):
        if sc != scenario or (sc, seed) not in b:
            continue
        ca, cb = sa["controllers"].get(ctrl), b[(sc, seed)]["controllers"].get(ctrl)
        if ca is None or cb is None:
            continue
        if both_reached and not (ca["reached_goal"] and cb["reached_goal"]):
            continue
        out.append((f(ca), f(cb)))
    return out


def variant_table(name, runs):
    print(f"\n### {name}\n")
    print(
        "| scenario | controller | reached [95 % Wilson] | input TV (v + omega) mean [95 % bootstrap] | "
        "v, omega sign flips per s (mean) | time to goal mean (reached) [s] | share outside model range mean (max) |"
    )
    print("|---|---|---|---|---|---|---|")
    for sc in sorted({k[0] for k in runs}):
        for ctrl in CONTROLLERS:
            rs = cell(runs, sc, ctrl)
            if not rs:
                continue
            k = sum(1 for r in rs if r["reached_goal"])
            lo, hi = wilson(k, len(rs))
            tvs = [tv(r) for r in rs]
            t = [r["time_to_goal"] for r in rs if r["reached_goal"]]
            fl = [r["smoothness"]["sign_flips_per_s"] for r in rs]
            out = [r["model_range"]["share_outside"] for r in rs if r.get("model_range")]
            outside = f"{statistics.mean(out):.3f} ({max(out):.3f})" if out else "(no range recorded)"
            print(
                f"| {sc} | {ctrl} | {k}/{len(rs)} [{lo:.2f}, {hi:.2f}] | {fmt_ci(*bootstrap_mean(tvs))} | "
                f"{statistics.mean(f['v'] for f in fl):.2f}, {statistics.mean(f['omega'] for f in fl):.2f} | "
                f"{statistics.mean(t):.2f} | {outside} |"
                if t
                else f"| {sc} | {ctrl} | {k}/{len(rs)} [{lo:.2f}, {hi:.2f}] | {fmt_ci(*bootstrap_mean(tvs))} | - | - | "
                f"{outside} |"
            )


def paired(title, a, b, ctrl="dropout_mpc"):
    print(
        f"\n{title} ({ctrl}): the ratio of the means over the seeds [95 % paired bootstrap], and the "
        "per-seed ratios' median (min-max):\n"
    )
    print("| scenario | seeds | input TV ratio | per seed | time-to-goal ratio (both reached) | per seed |")
    print("|---|---|---|---|---|---|")
    verdict = {}
    for sc in sorted({k[0] for k in a}):
        p_tv = pairs(a, b, sc, ctrl, tv)
        p_t = pairs(a, b, sc, ctrl, lambda c: c["time_to_goal"], both_reached=True)
        if not p_tv:
            continue
        row = [sc, str(len(p_tv))]
        ratios = {}
        for name, p in (("tv", p_tv), ("time", p_t)):
            if not p:
                row += ["-", "-"]
                ratios[name] = float("nan")
                continue
            m, lo, hi = bootstrap_ratio_of_means([x for x, _ in p], [y for _, y in p])
            per = [y / x for x, y in p if x > 0]
            row += [fmt_ci(m, lo, hi), f"{statistics.median(per):.2f} ({min(per):.2f}-{max(per):.2f})"]
            ratios[name] = (m, lo, hi)
        print("| " + " | ".join(row) + " |")
        verdict[sc] = ratios
    return verdict


def main(out):
    runs = {
        v: load(os.path.join(out, "runs", v))
        for v in sorted(os.listdir(os.path.join(out, "runs")))
        if os.path.isdir(os.path.join(out, "runs", v))
    }
    cfgs = sorted(glob.glob(os.path.join(out, "runs", "warthog_shipped", "*", "*", "config.json")))
    model = json.load(open(cfgs[0]))["model"]["weights"] if cfgs else "?"
    print(
        f"Warthog: the shipped model ({model}) on the plant fitted from its log, both goals "
        "(configs/warthog_{parking,point_goal}.json), seeds 0-9. Variants: `before` = the configs as they were "
        "(no rate term, the Jackal's input box), `range_only` = the box cut to the model's training range "
        "(mpc.input_bounds = model_range) with no rate term, `shipped` = the configs as shipped now."
    )
    for v in ("warthog_before", "warthog_range_only", "warthog_shipped"):
        if v in runs:
            variant_table(v, runs[v])
    if "warthog_before" in runs and "warthog_shipped" in runs:
        v1 = paired("Shipped against before", runs["warthog_before"], runs["warthog_shipped"])
        v2 = paired(
            "Shipped against range_only (the same input box: the rate terms' own effect on time)",
            runs["warthog_range_only"],
            runs["warthog_shipped"],
        )
        v3 = paired(
            "range_only against before (what keeping the inputs inside the data costs in time)",
            runs["warthog_before"],
            runs["warthog_range_only"],
        )
        print("\nTargets (Dropout MPC; ratios of the means over seeds 0-9, with their intervals):\n")
        for sc in sorted(v1):
            sh = cell(runs["warthog_shipped"], sc, "dropout_mpc")
            k = sum(1 for r in sh if r["reached_goal"])
            out_max = max(r["model_range"]["share_outside"] for r in sh)
            tv_r, t_b, t_r, t_cost = v1[sc]["tv"], v1[sc]["time"], v2[sc]["time"], v3[sc]["time"]
            ok = lambda v, lim: "met" if v[0] <= lim else "NOT met"  # noqa: E731
            print(
                f"- {sc}: input TV {fmt_ci(*tv_r)} x before (target <= 0.5: {ok(tv_r, 0.5)}); success {k}/{len(sh)} "
                f"(target all: {'met' if k == len(sh) else 'NOT met'}); largest share of inputs outside the model's "
                f"range {out_max:.3f} (target <= 0.05: {'met' if out_max <= 0.05 else 'NOT met'}); time to goal "
                f"{fmt_ci(*t_b)} x before (target <= 1.1: {ok(t_b, 1.1)}), {fmt_ci(*t_r)} x range_only, the same "
                f"input box ({ok(t_r, 1.1)} at 1.1); keeping the inputs inside the model's data alone costs "
                f"{fmt_ci(*t_cost)} x in time"
            )
    if "jackal_before" in runs:
        print(
            "\nJackal: the shipped model on the goal set (configs/goal_set.json: both paper scenarios and the ring "
            "of goals), seeds 0-19; `before` without the rate term, `after` with the Warthog configs' mpc.R_delta (no "
            "rate "
            "limit); the Jackal's shipped configs keep no rate term."
        )
        for v in ("jackal_before", "jackal_after"):
            variant_table(v, runs[v])
        for ctrl in CONTROLLERS:
            kb = sum(1 for s in runs["jackal_before"].values() if s["controllers"][ctrl]["reached_goal"])
            ka = sum(1 for s in runs["jackal_after"].values() if s["controllers"][ctrl]["reached_goal"])
            n = len(runs["jackal_before"])
            tb = statistics.mean(tv(s["controllers"][ctrl]) for s in runs["jackal_before"].values())
            ta = statistics.mean(tv(s["controllers"][ctrl]) for s in runs["jackal_after"].values())
            print(
                f"\n- {ctrl}: reached {kb}/{n} before, {ka}/{len(runs['jackal_after'])} after "
                f"(target: kept: {'met' if ka >= kb else 'NOT met'}); mean input TV {tb:.2f} -> {ta:.2f}"
            )


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) == 2 else 2)
    main(sys.argv[1])
