"""The report of scripts/warthog_models.sh: which model and plant the shipped Warthog configs run.

usage: tool.py warthog_models OUT STAMP_LINE

Reads OUT/velocity_state/report.md (scripts/velocity_state.sh's, rerun into OUT), OUT/fit_plant.json
(fit-plant --report on the whole log) and the sweep OUT/closed_loop (both configs, both models,
the shipped plant).
"""
import json
import os
import sys

import numpy as np

from dropout_mpc import rundir
from dropout_mpc.stats import mean_sd, t_interval, wilson_cell

CONTROLLERS = ("neural_mpc", "dropout_mpc")
MODELS = {"data/warthog_mlp.json": "kinematic", "data/warthog_velocity_mlp.json": "velocity-state"}


def pooled_prediction(path):
    """The pooled table of the leave-one-session-out report, as it is printed there."""
    lines = open(path).read().splitlines()
    start = lines.index("## Pooled over the held-out sessions")
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith("## "))
    return [line for line in lines[start + 1 : end] if line.strip()]


def closed_loop(rows):
    """Per model, scenario and controller: reached (Wilson), time to goal, step median, converged share;
    then the paired time to goal, velocity-state minus kinematic, over the seeds where both reached."""
    print("| model | scenario | controller | reached | time to goal [s] | step median [ms] | converged solves |")
    print("|---|---|---|---|---|---|---|")
    total = {}
    for w, model in MODELS.items():
        for sc in sorted({r["scenario"] for r in rows}):
            mine = [r for r in rows if r["model.weights"] == w and r["scenario"] == sc]
            for c in CONTROLLERS:
                ok = [r for r in mine if rundir.reached(r, c)]
                t = [float(r[f"{c}_time_to_goal"]) for r in ok]
                step = np.median([float(r[f"{c}_step_median_ms"]) for r in mine])
                conv = np.mean([float(r[f"{c}_converged_share"]) for r in mine])
                print(
                    f"| {model} | {sc} | {c} | {wilson_cell(len(ok), len(mine))} | {mean_sd(t)} | {step:.1f} | "
                    f"{100 * conv:.1f} % |"
                )
                k, n = total.get((model, c), (0, 0))
                total[(model, c)] = (k + len(ok), n + len(mine))
    paired = {}
    for c in CONTROLLERS:
        d = []
        for sc in sorted({r["scenario"] for r in rows}):
            by = {w: {r["seed"]: r for r in rows if r["model.weights"] == w and r["scenario"] == sc} for w in MODELS}
            kin, vel = (by[w] for w in MODELS)
            d += [
                float(vel[s][f"{c}_time_to_goal"]) - float(kin[s][f"{c}_time_to_goal"])
                for s in kin
                if s in vel and rundir.reached(kin[s], c) and rundir.reached(vel[s], c)
            ]
        paired[c] = (*t_interval(d), len(d)) if len(d) > 1 else None
    return total, paired


def prediction(out, stamp):
    """The header and section 1: prediction on unseen sessions."""
    print("# Which model and plant the shipped Warthog configs run\n")
    print(stamp + "\n")
    print("`configs/warthog_parking.json` and `configs/warthog_point_goal.json` are the Warthog's: a model")
    print("trained on its log and the plant fitted to the same log. Issue 50 asks that they run what predicts")
    print("best on unseen sessions, on the plant that replays best. Three measurements decide it.\n")
    print("## 1. Prediction on unseen sessions\n")
    print("`scripts/velocity_state.sh`, rerun here: each of the 7 logging sessions held out in turn, training")
    print("seeds 0-4 (its report: `results/real_robot/velocity_state/report.md`).\n")
    for line in pooled_prediction(os.path.join(out, "velocity_state", "report.md")):
        print(line)


def plant(out):
    """Section 2: the plant fit-plant writes, and how the others replay against it."""
    fp = json.load(open(os.path.join(out, "fit_plant.json")))
    rep = {s["plant"]: s for s in fp["replay"]}
    print("\n## 2. The plant that replays best\n")
    print(
        f"`fit-plant --log data/robot_logs/warthog_grass.csv` (defaults) writes the **{fp['written']['form']}** "
        f"plant: {fp['written']['why']}."
    )
    for name in ("bias", "lag"):
        s = rep.get(name)
        if s and s["heading_ratio_3s"]:
            r = s["heading_ratio_3s"]
            print(
                f"- {name} plant: 3 s heading RMS over the slip plant's {r['estimate']:.3f} "
                f"[{r['lo']:.3f}, {r['hi']:.3f}] on held-out segments."
            )
    lag = fp["lag"]
    print(
        f"- The lag: {'identified' if lag['identified'] else 'not identified'}; delay "
        f"{lag['delay']['estimate']:.2f} s [{lag['delay']['lo']:.2f}, {lag['delay']['hi']:.2f}]. The written plant "
        "has no delay, so there is no delay to compensate (`control.delay` stays 0).\n"
    )


def closed_loop_section(out):
    """Section 3: both models' closed loops on that plant. Returns the sweep's rows and its tallies."""
    print("## 3. Closed loop on that plant\n")
    rows = rundir.sweep_rows(os.path.join(out, "closed_loop"))
    seeds = sorted({int(r["seed"]) for r in rows})
    print(
        f"Both configs as shipped (their plant, `model_range`, rate terms), `model.weights` swept, plant seeds "
        f"{seeds[0]}-{seeds[-1]}. Reached with its 95 % Wilson interval; time to goal over the runs that reached it, "
        "mean and sd; converged solves: the mean share of solves ending `ok`.\n"
    )
    total, paired = closed_loop(rows)
    print("\nOver both scenarios:")
    for c in CONTROLLERS:
        cells = []
        for model in MODELS.values():
            k, n = total[(model, c)]
            cells.append(f"{model} {wilson_cell(k, n)}")
        p = paired[c]
        diff = "-" if p is None else f"{p[0]:+.2f} s [{p[1]:+.2f}, {p[2]:+.2f}] over {p[3]} paired runs"
        print(f"- {c}: reached {'; '.join(cells)}; time to goal, velocity-state minus kinematic: {diff}.")
    return rows, total, paired


def against_velocity(total, paired):
    """What speaks against the velocity-state model in closed loop, one phrase per finding."""
    against = []
    for c in CONTROLLERS:
        (kk, kn), (vk, vn) = total[("kinematic", c)], total[("velocity-state", c)]
        if vk / vn < kk / kn:
            against.append(f"{c} reaches the goal less often with it ({vk}/{vn} against {kk}/{kn})")
        p = paired[c]
        if p is not None and p[1] > 0:  # the interval lies above 0
            against.append(f"{c} arrives later with it ({p[0]:+.2f} s, interval above 0)")
    return against


def step_cost(rows):
    """Dropout MPC's median step [ms] and mean converged share, per model."""
    cost = {}
    for w, model in MODELS.items():
        mine = [r for r in rows if r["model.weights"] == w]
        cost[model] = (
            np.median([float(r["dropout_mpc_step_median_ms"]) for r in mine]),
            np.mean([float(r["dropout_mpc_converged_share"]) for r in mine]),
        )
    return cost


def plain_reading(out, rows, total, paired):
    """What the configs run, and the plain reading that decides it."""
    shipped = {
        json.load(open(f"configs/{sc}.json"))["model"]["weights"] for sc in ("warthog_parking", "warthog_point_goal")
    }
    print(
        f"\n## What the configs run\n\n`model.weights` = {', '.join(sorted(shipped))}, on the plant fit-plant writes.\n"
    )
    print("Plain reading:")
    pred = prediction_ratios(os.path.join(out, "velocity_state", "report.md"))
    better = all(v < k for v, k in zip(pred["velocity network"], pred["kinematic network"]))
    print(
        f"- Prediction: the velocity-state network's MSE over the unicycle's is "
        f"{', '.join(f'{x:.3f}' for x in pred['velocity network'])} (xdot, ydot, thetadot), the kinematic one's "
        f"{', '.join(f'{x:.3f}' for x in pred['kinematic network'])}: "
        + ("the velocity-state model predicts every output better." if better else "not better on every output.")
    )
    against = against_velocity(total, paired)
    print(
        "- Closed loop on the written plant: "
        + (
            "; ".join(against)
            if against
            else "no controller reaches the goal less often or arrives later with the velocity-state model"
        )
        + "."
    )
    (ks, kc), (vs, vc) = (step_cost(rows)[m] for m in ("kinematic", "velocity-state"))
    print(
        f"- What it costs (Dropout MPC, both scenarios): step median {vs:.1f} ms against {ks:.1f} ms "
        f"({vs / ks:.1f}x: five states and four network inputs), {100 * vc:.1f} % of solves converged against "
        f"{100 * kc:.1f} %."
    )
    print("- The written plant has no lag, so these closed loops cannot show what the learned lag is worth on the")
    print("  robot; they show whether it costs anything on the plant the log supports.")
    choice = "data/warthog_velocity_mlp.json" if better and not against else "data/warthog_mlp.json"
    print(
        f"- By these measurements the configs should run `{choice}`; they run "
        f"{'it' if shipped == {choice} else ', '.join(sorted(shipped)) + ' (NOT what the measurements choose)'}."
    )


def prediction_ratios(path):
    """Per network row of the pooled table: its three MSE ratios over the unicycle with slip."""
    out = {}
    for line in pooled_prediction(path):
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] in ("kinematic network", "velocity network"):
            out[cells[0]] = [float(x.split("[")[0]) for x in cells[2].split("],")]
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if argv and argv[0] in ("-h", "--help") else 2)
    out, stamp = argv
    prediction(out, stamp)
    plant(out)
    plain_reading(out, *closed_loop_section(out))


if __name__ == "__main__":
    main()
