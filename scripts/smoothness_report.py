#!/usr/bin/env python3
"""The smoothness study's report (issue 36): input total variation, success, time to goal and the
share of inputs outside the model's range, before and after the input-rate terms, per seed pairs.

  scripts/smoothness_report.py RESULTS_DIR     (written by scripts/smoothness_study.sh)

RESULTS_DIR/runs/<variant> are sweeps; each variant is one setting of the rate and bound keys
over the same scenarios and seeds, so runs pair by (scenario, seed).
"""
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rundir  # noqa: E402
from stats import bootstrap_mean, wilson  # noqa: E402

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


def ratios(a, b, scenario, ctrl, f, both_reached=False):
    """Per-seed b/a of f over the seeds both variants ran (and, if asked, both reached)."""
    out = []
    for (sc, seed), sa in sorted(a.items()):
        if sc != scenario or (sc, seed) not in b:
            continue
        ca, cb = sa["controllers"].get(ctrl), b[(sc, seed)]["controllers"].get(ctrl)
        if ca is None or cb is None:
            continue
        if both_reached and not (ca["reached_goal"] and cb["reached_goal"]):
            continue
        va, vb = f(ca), f(cb)
        if va and va > 0:
            out.append(vb / va)
    return out


def variant_table(name, runs):
    print(f"\n### {name}\n")
    print("| scenario | controller | reached [95 % Wilson] | input TV (v + omega) mean [95 % bootstrap] | "
          "v, omega sign flips per s (mean) | time to goal mean (reached) [s] | share outside model range mean (max) |")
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
            print(f"| {sc} | {ctrl} | {k}/{len(rs)} [{lo:.2f}, {hi:.2f}] | {fmt_ci(*bootstrap_mean(tvs))} | "
                  f"{statistics.mean(f['v'] for f in fl):.2f}, {statistics.mean(f['omega'] for f in fl):.2f} | "
                  f"{statistics.mean(t):.2f} | {outside} |" if t else
                  f"| {sc} | {ctrl} | {k}/{len(rs)} [{lo:.2f}, {hi:.2f}] | {fmt_ci(*bootstrap_mean(tvs))} | - | - | {outside} |")


def paired(title, a, b, ctrl="dropout_mpc"):
    print(f"\n{title} ({ctrl}; per-seed ratios, mean [95 % bootstrap], min-max):\n")
    print("| scenario | seeds | input TV ratio | time-to-goal ratio (both reached) |")
    print("|---|---|---|---|")
    verdict = {}
    for sc in sorted({k[0] for k in a}):
        r_tv = ratios(a, b, sc, ctrl, tv)
        r_t = ratios(a, b, sc, ctrl, lambda c: c["time_to_goal"], both_reached=True)
        if not r_tv:
            continue
        mt, mt_lo, mt_hi = bootstrap_mean(r_tv)
        line = f"| {sc} | {len(r_tv)} | {fmt_ci(mt, mt_lo, mt_hi)} ({min(r_tv):.2f}-{max(r_tv):.2f}) | "
        if r_t:
            m, lo, hi = bootstrap_mean(r_t)
            line += f"{fmt_ci(m, lo, hi)} ({min(r_t):.2f}-{max(r_t):.2f}) |"
        else:
            m = float("nan")
            line += "- |"
        print(line)
        verdict[sc] = (mt, m)
    return verdict


def main(out):
    runs = {v: load(os.path.join(out, "runs", v)) for v in sorted(os.listdir(os.path.join(out, "runs")))
            if os.path.isdir(os.path.join(out, "runs", v))}
    print("Warthog: the shipped model (data/warthog_mlp.json) on the plant fitted from its log, both goals "
          "(configs/warthog_{parking,point_goal}.json), seeds 0-9. Variants: `before` = the configs as they were "
          "(no rate term, the Jackal's input box), `range_only` = the box cut to the model's training range "
          "(mpc.input_bounds = model_range) with no rate term, `shipped` = the configs as shipped now.")
    for v in ("warthog_before", "warthog_range_only", "warthog_shipped"):
        if v in runs:
            variant_table(v, runs[v])
    if "warthog_before" in runs and "warthog_shipped" in runs:
        v1 = paired("Shipped against before", runs["warthog_before"], runs["warthog_shipped"])
        v2 = paired("Shipped against range_only (the same input box: the rate terms' own effect on time)",
                    runs["warthog_range_only"], runs["warthog_shipped"])
        v3 = paired("range_only against before (what keeping the inputs inside the data costs in time)",
                    runs["warthog_before"], runs["warthog_range_only"])
        print("\nTargets (Dropout MPC):\n")
        for sc in sorted(v1):
            sh = cell(runs["warthog_shipped"], sc, "dropout_mpc")
            k = sum(1 for r in sh if r["reached_goal"])
            out_max = max(r["model_range"]["share_outside"] for r in sh)
            print(f"- {sc}: TV ratio {v1[sc][0]:.2f} (target <= 0.5: {'met' if v1[sc][0] <= 0.5 else 'NOT met'}); "
                  f"success {k}/{len(sh)} (target all: {'met' if k == len(sh) else 'NOT met'}); "
                  f"largest share outside the model's range {out_max:.3f} (target <= 0.05: "
                  f"{'met' if out_max <= 0.05 else 'NOT met'}); time ratio against before {v1[sc][1]:.2f} "
                  f"(target <= 1.1: {'met' if v1[sc][1] <= 1.1 else 'NOT met'}), against range_only "
                  f"{v2[sc][1]:.2f} ({'met' if v2[sc][1] <= 1.1 else 'NOT met'} at 1.1); range_only alone costs "
                  f"{v3[sc][1]:.2f}x in time")
    if "jackal_before" in runs:
        print("\nJackal: the shipped model on the goal set (configs/goal_set.json: both paper scenarios and the ring "
              "of goals), seeds 0-19; `before` without the rate term, `after` with the Warthog configs' mpc.R_delta (no rate "
              "limit); the Jackal's shipped configs keep no rate term.")
        for v in ("jackal_before", "jackal_after"):
            variant_table(v, runs[v])
        for ctrl in CONTROLLERS:
            kb = sum(1 for s in runs["jackal_before"].values() if s["controllers"][ctrl]["reached_goal"])
            ka = sum(1 for s in runs["jackal_after"].values() if s["controllers"][ctrl]["reached_goal"])
            n = len(runs["jackal_before"])
            tb = statistics.mean(tv(s["controllers"][ctrl]) for s in runs["jackal_before"].values())
            ta = statistics.mean(tv(s["controllers"][ctrl]) for s in runs["jackal_after"].values())
            print(f"\n- {ctrl}: reached {kb}/{n} before, {ka}/{len(runs['jackal_after'])} after "
                  f"(target: kept: {'met' if ka >= kb else 'NOT met'}); mean input TV {tb:.2f} -> {ta:.2f}")


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) == 2 else 2)
    main(sys.argv[1])
