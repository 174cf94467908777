"""The tables of scripts/layout_step_time.sh: the Dropout MPC step over 5 states against 3.

    tool.py layout_step_time RUNS_DIR ROUNDS
"""
import os
import statistics
import sys

from dropout_mpc import rundir
from dropout_mpc.stats import bootstrap_ratio_of_means


def run_figures(d):
    """(step median [ms], evaluations per step, microseconds per evaluation, reached) of a run."""
    m = rundir.metrics(d, "dropout_mpc")
    evals = sum(int(r["evaluations"]) for r in rundir.csv_rows(d, "dropout_mpc", rundir.SOLVES))
    steps = m["step_time_ms"]["per_step"]
    return (m["step_time_ms"]["median"], evals / len(steps), 1e3 * sum(steps) / evals, m["reached_goal"])


def main():
    out, rounds = sys.argv[1], int(sys.argv[2])
    rows = []
    for r in range(1, rounds + 1):
        # The seeds the script ran (0-9 unless SEEDS said otherwise), in order.
        seeds = sorted({int(d.split("_")[1][1:]) for d in os.listdir(out) if d.startswith(f"r{r}_s")})
        for s in seeds:
            k = run_figures(os.path.join(out, f"r{r}_s{s}_kinematic"))
            v = run_figures(os.path.join(out, f"r{r}_s{s}_velocity"))
            rows.append((r, s, k, v))
    print("Dropout MPC (M = 10, box_ddp, 2 threads) on configs/warthog_point_goal.json, one run per seed and model,")
    print("kinematic (3 states) then velocity-state (5 states), interleaved; both networks 16 softplus units.\n")
    print(
        "| round | seed | 3-state step median [ms] | 5-state | ratio | evals/step 3 | 5 | us/eval 3 | 5 | ratio | "
        "reached 3 / 5 |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r, s, k, v in rows:
        print(
            f"| {r} | {s} | {k[0]:.2f} | {v[0]:.2f} | {v[0] / k[0]:.2f} | {k[1]:.0f} | {v[1]:.0f} | {k[2]:.1f} | "
            f"{v[2]:.1f} | {v[2] / k[2]:.2f} | {'yes' if k[3] else 'no'} / {'yes' if v[3] else 'no'} |"
        )
    print()
    for name, i in (("step median", 0), ("wall time per objective evaluation", 2), ("evaluations per step", 1)):
        ratio, lo, hi = bootstrap_ratio_of_means([k[i] for _, _, k, _ in rows], [v[i] for _, _, _, v in rows])
        per = [v[i] / k[i] for _, _, k, v in rows]
        print(
            f"- {name}: 5-state / 3-state = {ratio:.2f} (ratio of means over the {len(rows)} paired runs, 95 % "
            f"paired bootstrap {lo:.2f}-{hi:.2f}); per-run ratios median {statistics.median(per):.2f}, range "
            f"{min(per):.2f}-{max(per):.2f}"
        )
    n_over = sum(v[0] / k[0] > 1.5 for _, _, k, v in rows)
    print(f"- runs whose 5-state step median exceeds 1.5x the 3-state one: {n_over} of {len(rows)}")
    print("\nThe two networks are different models, so their closed loops differ (paths, solver evaluations); the")
    print("time per objective evaluation (a rollout with its derivatives) is the layout's own cost, the step")
    print("median what a user sees.")


if __name__ == "__main__":
    main()
