"""The report of scripts/study_lag.sh: kinematic and velocity-state networks on the lagged Jackal.

    tool.py study_lag RUNS_DIR...

Each RUNS_DIR (one per lag, named tau_<omega's time constant>) holds the models (models/*.json,
models/datagen.json) and the sweeps lambda_0.7 (neural_mpc, dropout_mpc), lambda_0.5
(dropout_mpc) and oracle (oracle_mpc). Definitions: reached, the run's reached_goal;
success pooled over goals and seeds with the 95 % Wilson interval; time to goal over the reached
runs; overshoot, the largest distance the robot's position went past the goal along the
start-to-goal direction (0 when it never passed it); input TV, the applied input's total variation
(v + omega, metrics.json smoothness); brackets, 95 % percentile bootstrap over the
runs (seeded by the values); paired comparisons per (scenario, seed), the same plant noise, with the
exact sign test on the pairs that differ in reached.
"""
import json
import math
import os
import sys

from dropout_mpc import rundir  # noqa: E402
from dropout_mpc.stats import bootstrap_mean, sign_test, wilson  # noqa: E402

MODELS = ("kinematic", "velocity", "velocity_scarce")


def overshoot(run, controller):
    cfg = rundir.config(run)
    s, g = cfg["scenario"]["start"], cfg["scenario"]["goal"]
    dx, dy = g[0] - s[0], g[1] - s[1]
    n = math.hypot(dx, dy)
    if n < 1e-9:
        return 0.0
    best = 0.0
    for r in rundir.csv_rows(run, controller, rundir.TRAJECTORY):
        best = max(best, ((float(r["x"]) - g[0]) * dx + (float(r["y"]) - g[1]) * dy) / n)
    return best


def runs_of(sweep, controller):
    """{(model, scenario, seed): (reached, time to goal, overshoot, final error, input TV)} of one sweep."""
    out = {}
    for run in rundir.sweep_runs(sweep):
        cfg = rundir.config(run)
        model = os.path.basename(cfg["model"]["weights"])[: -len(".json")]
        m = rundir.metrics(run, controller)
        key = (model, cfg["scenario"]["name"], cfg["plant"]["seed"])
        tv = m["smoothness"]["input_tv"]
        out[key] = (
            bool(m["reached_goal"]),
            m["time_to_goal"],
            overshoot(run, controller),
            math.hypot(m["final_error"]["position"], m["final_error"]["heading"]),
            tv["v"] + tv["omega"],
        )
    return out


def fmt_mean(values, digits=2):
    if not values:
        return "-"
    m, lo, hi = bootstrap_mean(values)
    return f"{m:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def row(name, runs):
    k, n = sum(r[0] for r in runs), len(runs)
    lo, hi = wilson(k, n)
    times = [r[1] for r in runs if r[0]]
    return (
        f"| {name} | {k}/{n} | {100 * k / n:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | {fmt_mean(times)} | "
        f"{fmt_mean([r[2] for r in runs], 3)} | {fmt_mean([r[3] for r in runs], 3)} | "
        f"{fmt_mean([r[4] for r in runs], 1)} |"
    )


def paired(a, b):
    """Pairs present in both: (a reached only, b reached only, mean time difference b - a where both reached)."""
    keys = sorted(set(a) & set(b))
    a_only = sum(a[k][0] and not b[k][0] for k in keys)
    b_only = sum(b[k][0] and not a[k][0] for k in keys)
    dt = [b[k][1] - a[k][1] for k in keys if a[k][0] and b[k][0]]
    return len(keys), a_only, b_only, dt


def lag_section(runs):
    """One lag's tables and reading."""
    tau = json.load(open(os.path.join(runs, "models", "datagen.json")))["plant"]["time_constant"]
    sets = {
        "neural_mpc": runs_of(os.path.join(runs, "lambda_0.7"), "neural_mpc"),
        "dropout_mpc (lambda 0.7)": runs_of(os.path.join(runs, "lambda_0.7"), "dropout_mpc"),
        "dropout_mpc (lambda 0.5)": runs_of(os.path.join(runs, "lambda_0.5"), "dropout_mpc"),
    }
    oracle = runs_of(os.path.join(runs, "oracle"), "oracle_mpc")
    print(f"## Lag tau = {tau[0]} s on v, {tau[1]} s on omega\n")
    print("| model | inputs | training rows | held-out MSE (forward, lateral, heading rate) |")
    print("|---|---|---|---|")
    for name in MODELS:
        w = json.load(open(os.path.join(runs, "models", name + ".json")))
        t = w["training"]
        print(
            f"| {name} | {', '.join(w['inputs'])} | {t['n_train']} | "
            f"{', '.join(f'{v:.2e}' for v in t['test_mse'])} |"
        )
    print(
        "\n| model / controller | reached | success [95 % Wilson] | time to goal [s] (reached) | overshoot [m] | "
        "final error | input TV |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in MODELS:
        for ctrl, res in sets.items():
            rs = [v for k, v in sorted(res.items()) if k[0] == name]
            if rs:
                print(row(f"{name} / {ctrl}", rs))
    print(row("oracle_mpc (the plant's lag)", [v for _, v in sorted(oracle.items())]))
    print("\nPaired (same goal and plant noise):\n")
    print(
        "| comparison | pairs | first only reached | second only reached | sign test p | time to goal, second - first "
        "[s] |"
    )
    print("|---|---|---|---|---|---|")
    lines = []
    for name in MODELS:
        for ctrl in ("dropout_mpc (lambda 0.7)", "dropout_mpc (lambda 0.5)"):
            lines.append((f"{name}: neural_mpc vs {ctrl}", sets["neural_mpc"], sets[ctrl], name, name))
    for ctrl in ("neural_mpc", "dropout_mpc (lambda 0.7)"):
        lines.append((f"{ctrl}: kinematic vs velocity", sets[ctrl], sets[ctrl], "kinematic", "velocity"))
        lines.append((f"{ctrl}: velocity vs velocity_scarce", sets[ctrl], sets[ctrl], "velocity", "velocity_scarce"))
    findings = {}
    for label, a, b, ma, mb in lines:
        a2 = {k[1:]: v for k, v in a.items() if k[0] == ma}
        b2 = {k[1:]: v for k, v in b.items() if k[0] == mb}
        n, a_only, b_only, dt = paired(a2, b2)
        p = sign_test(b_only, a_only)
        findings[label] = (n, a_only, b_only, p, dt)
        print(f"| {label} | {n} | {a_only} | {b_only} | {p:.3g} | {fmt_mean(dt)} |")
    print("\nReading:\n")
    for name in MODELS:
        n, a_only, b_only, p, dt = findings[f"{name}: neural_mpc vs dropout_mpc (lambda 0.7)"]
        if a_only == b_only == 0:
            verdict = "reach the same runs"
        elif p < 0.05:
            verdict = (
                "Dropout MPC reaches more" if b_only > a_only else "Dropout MPC reaches fewer"
            ) + f" (p = {p:.2g})"
        else:
            verdict = f"differ in {a_only + b_only} runs, which the sign test cannot tell from chance (p = {p:.2g})"
        m = bootstrap_mean(dt)[0] if dt else float("nan")
        print(
            f"- {name}: neural MPC and Dropout MPC (lambda 0.7) {verdict}; where both reach, Dropout MPC takes "
            f"{m:+.2f} s on average."
        )
    n, a_only, b_only, p, dt = findings["neural_mpc: kinematic vs velocity"]
    k = [v for kk, v in sets["neural_mpc"].items() if kk[0] == "kinematic"]
    v = [w for kk, w in sets["neural_mpc"].items() if kk[0] == "velocity"]
    mean = lambda xs: sum(xs) / len(xs) if xs else float("nan")  # noqa: E731
    print(
        f"- What the kinematic model loses (neural MPC): {sum(r[0] for r in k)}/{len(k)} reached against "
        f"{sum(r[0] for r in v)}/{len(v)}; {bootstrap_mean(dt)[0]:+.2f} s to the goal with the velocity-state model "
        f"where both reach; overshoot {mean([r[2] for r in k]):.3f} m against {mean([r[2] for r in v]):.3f} m; "
        f"input TV {mean([r[4] for r in k]):.1f} against {mean([r[4] for r in v]):.1f}.\n"
    )
    return tau, findings, sets, oracle


def main():
    print("# Dropout MPC where the model misses the dynamics: the Jackal with an actuator lag\n")
    print("Plant: the simulated Jackal (slip 0.95, 0.9; noise as the run defaults) with a first-order lag per")
    print("channel after the saturation. The time constants are the Warthog's fits: `fit-plant --lag` on the shipped")
    print("log gave 0.097 s (v) and 1.024 s (omega) before issue 50, which reports that lag as not identified")
    print("(results/plant_identification/report.md); the yaw pole on the Warthog session the project never trained")
    print("on gives 0.34 s. Goal set (configs/goal_set.json, 16 goals) x seeds as run, 15 s per goal, box_ddp (the")
    print("default). Each lag has its own data (10 Hz, 44000 examples) and networks.\n")
    results = [lag_section(runs) for runs in sys.argv[1:]]
    print("## The plain reading\n")
    for tau, findings, sets, oracle in results:
        kin = findings["kinematic: neural_mpc vs dropout_mpc (lambda 0.7)"]
        kv = findings["neural_mpc: kinematic vs velocity"]
        changed = kin[1] + kin[2]
        vel_ok = all(
            sum(r[0] for kk, r in res.items() if kk[0] == "velocity") == sum(1 for kk in res if kk[0] == "velocity")
            for res in sets.values()
        )
        print(
            f"- Lag ({tau[0]} s, {tau[1]} s): Dropout MPC (lambda 0.7) changes {changed} of {kin[0]} arrivals of the "
            f"kinematic model (sign test p = {kin[3]:.2g}) and takes {bootstrap_mean(kin[4])[0]:+.2f} s where both "
            f"reach; the velocity-state model reaches the goal {-bootstrap_mean(kv[4])[0]:.2f} s sooner than the "
            f"kinematic one with neural MPC; every velocity-state run reached: {'yes' if vel_ok else 'no'}; the "
            f"oracle reached {sum(r[0] for r in oracle.values())}/{len(oracle)}."
        )
    print("- So Dropout MPC does not help a model that misses the dynamics here, as it did not help a model that fits")
    print("  them badly (results/study_overfit/report.md): it moves no arrival and costs time. What helps is the")
    print("  structure: the velocity-state network, even on 5 % of the data. The oracle is slower than the")
    print("  velocity-state networks; a likely cause, not measured here: it solves from the velocity the poses show")
    print("  over the last period (the controllers' estimate), where its model's v_b is the instantaneous one, and")
    print("  the networks were trained on the former.")


if __name__ == "__main__":
    main()
