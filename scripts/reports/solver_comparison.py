#!/usr/bin/env python3
"""Tables of scripts/solver_comparison.sh from its run, audit and sweep directories."""
import sys
import csv
import glob
import json
import os
import statistics

from dropout_mpc import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's


def med(v):
    v = [x for x in v if x is not None]
    return statistics.median(v) if v else float("nan")


def fmt(x, p=2):
    return "-" if x != x else (f"{x:.{p}g}" if abs(x) < 1e-2 and x != 0 else f"{x:.{p}f}")


def sweep_cells(out, names):
    """(scenario, M, lambda) -> the jobs of the named sweeps."""
    cells = {}
    for sweep in names:
        if not os.path.isdir(f"{out}/{sweep}"):
            continue
        for r in rundir.sweep_rows(f"{out}/{sweep}"):
            k = (r["scenario"], int(float(r["ensemble.M"])), float(r["ensemble.lambda"]))
            cells.setdefault(k, []).append(r)
    return cells


def reached(rs, ctrl):
    return [x for x in rs if x[ctrl + "_reached"] in ("1", "true", "True")]


def mean_time(rs, ctrl):
    t = [float(x[ctrl + "_time_to_goal"]) for x in reached(rs, ctrl)]
    return fmt(statistics.mean(t)) if t else "-"


def discordant_pairs(audit_csv):
    """Per audited step, the member pairs the used costs rank the other way round from the local
    reference costs; each with the larger rel_gap of the two members. Also the number of steps."""
    steps = {}
    for r in csv.DictReader(open(audit_csv)):
        if r["member"] != "nn":
            steps.setdefault(int(r["step"]), []).append((float(r["cost"]), float(r["local_cost"]), float(r["rel_gap"])))
    pairs = []
    for ms in steps.values():
        for i in range(len(ms)):
            for j in range(i + 1, len(ms)):
                if (ms[i][0] - ms[j][0]) * (ms[i][1] - ms[j][1]) < 0:
                    pairs.append(max(ms[i][2], ms[j][2]))
    return pairs, len(steps)


SETTINGS = [
    ("slsqp_budget15", "SLSQP, budget 15 + tail blocking (the default before issue 23)"),
    ("slsqp_converged", "SLSQP converged (unblocked, <= 1000 evals)"),
    ("box_ddp", "box_ddp converged (unblocked), own warm start"),
    ("box_ddp_feedback", "box_ddp converged, feedback warm start (the default)"),
]


def print_solver_table(out):
    """Per scenario and member solver: arrivals, times, step times and the audit's figures."""
    print(
        "| scenario | member solver | Dropout reached | Dropout time to goal [s] | Dropout step median / p95 [ms] |"
        " audit median_rel_gap | median_rel_gap_multistart | median_spearman | neural reached | neural time [s] |"
        " neural audit median_rel_gap |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for scen in ["parking", "point_goal"]:
        for key, label in SETTINGS:
            runs = rundir.sweep_runs(f"{out}/{key}", scen)
            if not runs:
                continue
            d = {
                "reached": [],
                "t": [],
                "med": [],
                "p95": [],
                "gap": [],
                "gapm": [],
                "rho": [],
                "nreached": [],
                "nt": [],
                "ngap": [],
            }
            for r in runs:
                s = rundir.summary(r)["controllers"]
                dm, nm = s["dropout_mpc"], s["neural_mpc"]
                d["reached"].append(dm["reached_goal"])
                d["nreached"].append(nm["reached_goal"])
                if dm["reached_goal"]:
                    d["t"].append(dm["time_to_goal"])
                if nm["reached_goal"]:
                    d["nt"].append(nm["time_to_goal"])
                d["med"].append(dm["step_time_ms"]["median"])
                d["p95"].append(dm["step_time_ms"]["p95"])
                for ctrl, g in (("dropout_mpc", "gap"), ("neural_mpc", "ngap")):
                    p = os.path.join(r, ctrl, rundir.AUDIT)
                    if os.path.exists(p):
                        a = json.load(open(p))
                        d[g].append(a["median_rel_gap"])
                        if ctrl == "dropout_mpc":
                            d["gapm"].append(a["median_rel_gap_multistart"])
                            d["rho"].append(a["median_spearman"])
            n = len(runs)
            print(
                f"| {scen} | {label} | {sum(d['reached'])}/{n} | "
                f"{fmt(statistics.mean(d['t']) if d['t'] else float('nan'))} |"
                f" {fmt(med(d['med']))} / {fmt(med(d['p95']))} | {fmt(med(d['gap']), 2)} | {fmt(med(d['gapm']), 2)} |"
                f" {fmt(med(d['rho']), 3)} | {sum(d['nreached'])}/{n} |"
                f" {fmt(statistics.mean(d['nt']) if d['nt'] else float('nan'))} | {fmt(med(d['ngap']), 2)} |"
            )
    print(
        "\nMedians over the 10 runs of each run's median (step times, audit figures); time to goal is the mean of the"
        " runs that reached.\n"
    )


def print_sweep_table(out):
    """The M and lambda sweeps with box_ddp, own and feedback warm start."""
    print(
        "| scenario | M | lambda | Dropout MPC reached (box_ddp) | Dropout time to goal [s] | Dropout step median "
        "[ms] |"
        " neural MPC reached | neural time [s] | Dropout reached, feedback warm start | Dropout time, feedback [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")

    own = sweep_cells(out, ["sweep_box_ddp_M", "sweep_box_ddp_lambda"])
    feedback = sweep_cells(out, ["sweep_box_ddp_feedback_M", "sweep_box_ddp_feedback_lambda"])
    for k in sorted(own):
        rs, fb = own[k], feedback.get(k, [])
        steps = [
            float(x["dropout_mpc_step_median_ms"])
            for x in rs
            if x.get("dropout_mpc_step_median_ms") not in (None, "", "nan")
        ]
        fb_cells = f"{len(reached(fb, 'dropout_mpc'))}/{len(fb)} | {mean_time(fb, 'dropout_mpc')}" if fb else "- | -"
        print(
            f"| {k[0]} | {k[1]} | {k[2]:g} | {len(reached(rs, 'dropout_mpc'))}/{len(rs)} | "
            f"{mean_time(rs, 'dropout_mpc')} |"
            f" {fmt(med(steps))} | {len(reached(rs, 'neural_mpc'))}/{len(rs)} | {mean_time(rs, 'neural_mpc')} |"
            f" {fb_cells} |"
        )


def print_rank_swaps(out):
    """The member pairs that the used costs order the other way round from the reference costs."""
    print(
        "\nWhat the rank swaps behind median_spearman are: member pairs that the used costs order the other way"
        " round from the local reference costs, over all audited steps of the 10 runs, with the larger rel_gap of"
        " the two members (a pair of converged solves, both gaps <= 1e-4, would be a swap of near-equal costs).\n"
    )
    print(
        "| scenario | member solver | audited steps | discordant pairs | pairs with both gaps <= 1e-4 |"
        " larger gap of the pair: min / median |"
    )
    print("|---|---|---|---|---|---|")
    for scen in ["parking", "point_goal"]:
        for key, label in SETTINGS:
            pairs, n_steps = [], 0
            for p in sorted(glob.glob(f"{out}/{key}/{scen}/*/dropout_mpc/{rundir.FILES['audit_csv']}")):
                pr, ns = discordant_pairs(p)
                pairs += pr
                n_steps += ns
            if not n_steps:
                continue
            tiny = sum(g <= 1e-4 for g in pairs)
            gaps = f"{fmt(min(pairs), 2)} / {fmt(med(pairs), 2)}" if pairs else "- / -"
            print(f"| {scen} | {label} | {n_steps} | {len(pairs)} | {tiny} | {gaps} |")


def main():
    if any(a in ("-h", "--help") for a in sys.argv[1:]):
        print(__doc__.strip())
        sys.exit(0)

    out = sys.argv[1]
    print_solver_table(out)
    print_sweep_table(out)
    print_rank_swaps(out)


if __name__ == "__main__":
    main()
