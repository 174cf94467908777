"""Markdown tables of scripts/real_robot.sh: held-out MSE and the closed loop on the fitted plant.

    /usr/bin/python3 scripts/tool.py real_robot results/real_robot/<robot>
"""
import sys

if __name__ == "__main__" and any(a in ("-h", "--help") for a in sys.argv[1:]):
    print(__doc__.strip())
    sys.exit(0)
import json
import os
import statistics

from dropout_mpc.stats import wilson  # noqa: E402

from dropout_mpc import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's


def main(out):
    ev = json.load(open(os.path.join(out, "evaluate.json")))
    print(
        f"MSE on {ev['scored']} ({ev['n_scored']} rows; the unicycle fitted on {ev['baselines_fitted_on']}, "
        f"{ev['n_fit']} rows), world frame, (m/s)^2 and (rad/s)^2, R^2 in brackets:\n"
    )
    print("| model | xdot | ydot | thetadot |")
    print("|---|---|---|---|")
    rows = [
        ("network (full)", ev["network"]),
        (
            f"unicycle with slip ({ev['unicycle_slip']['slip_v']:.3f}, {ev['unicycle_slip']['slip_omega']:.3f})",
            ev["unicycle_slip"],
        ),
        ("zero", ev["zero"]),
    ]
    for name, r in rows:
        print(f"| {name} | " + " | ".join(f"{m:.4f} [{q:.3f}]" for m, q in zip(r["mse"], r["r2"])) + " |")
    ev = json.load(open(os.path.join(out, "evaluate_velocity.json")))
    print(
        f"\nThe velocity-state model (inputs v, omega and the previous measured rates v_b, omega_b) on "
        f"{ev['scored']} ({ev['n_scored']} rows that know their previous rates; baselines fitted on "
        f"{ev['baselines_fitted_on']}, {ev['n_fit']} rows), as above:\n"
    )
    print("| model | xdot | ydot | thetadot |")
    print("|---|---|---|---|")
    lag = ev["lag_line"]
    rows = [
        ("velocity-state network (full)", ev["network"]),
        (f"first-order lag line (poles {lag['pole'][0]:.3f}, {lag['pole'][1]:.3f})", lag),
        (
            f"unicycle with slip ({ev['unicycle_slip']['slip_v']:.3f}, {ev['unicycle_slip']['slip_omega']:.3f})",
            ev["unicycle_slip"],
        ),
        ("zero", ev["zero"]),
    ]
    for name, r in rows:
        print(f"| {name} | " + " | ".join(f"{m:.4f} [{q:.3f}]" for m, q in zip(r["mse"], r["r2"])) + " |")
    print("\nClosed loop on the fitted plant, seeds 0-9 (tolerance 0.05; time to goal over the runs that reached):\n")
    print(
        "| scenario | controller | reached [95 % Wilson] | time to goal median (min-max) [s] | final error median [m] |"
    )
    print("|---|---|---|---|---|")
    by_scenario = {}
    for d in rundir.sweep_runs(os.path.join(out, "runs")):  # sorted: scenario, then job
        by_scenario.setdefault(os.path.basename(os.path.dirname(d)), []).append(rundir.summary(d))
    for sc, sums in by_scenario.items():
        for ctrl in ("neural_mpc", "dropout_mpc"):
            cs = [s["controllers"][ctrl] for s in sums]
            k, n = sum(c["reached_goal"] for c in cs), len(cs)
            lo, hi = wilson(k, n)
            t = [c["time_to_goal"] for c in cs if c["reached_goal"]]
            tt = f"{statistics.median(t):.1f} ({min(t):.1f}-{max(t):.1f})" if t else "-"
            fe = statistics.median(c["final_error"]["norm"] for c in cs)
            print(f"| {sc} | {ctrl} | {k}/{n} [{lo:.2f}, {hi:.2f}] | {tt} | {fe:.3f} |")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: tool.py real_robot results/real_robot/<robot>")
    main(sys.argv[1])
