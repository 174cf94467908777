"""The report of scripts/velocity_state.sh, from its runs directory.

usage: tool.py velocity_state RUNS LAST_SESSION "SEEDS"

Reads RUNS/{kinematic,velocity,residual}_s{seed}_k{session}.eval.json (`evaluate` on each model's own
held-out session). Every model is scored on the same rows: the held-out session's rows that know
their previous rates; the unicycle with slip and the first-order lag line are the velocity
model's evaluation's baselines, fitted on the other sessions' rows that know theirs.
"""
import json
import sys

import numpy as np
from dropout_mpc.stats import t_interval


OUT = ("xdot", "ydot", "thetadot")
MODELS = ("kinematic", "velocity", "residual")
BASELINES = ("unicycle with slip", "first-order lag line")


def load(runs, model, seed, k):
    with open(f"{runs}/{model}_s{seed}_k{k}.eval.json") as f:
        return json.load(f)


def f3(x, p=3):
    return ", ".join(f"{q:.{p}f}" for q in x)


def seed_interval(values):
    """Mean over the seeds and its 95 % t interval, per output (values: seeds x 3)."""
    return tuple(np.array(c) for c in zip(*(t_interval(values[:, j]) for j in range(values.shape[1]))))


def versus_lag(ratios, m):
    rl, rl_lo, rl_hi = ratios[m][1]
    below = [OUT[c] for c in range(3) if rl_hi[c] < 1.0]
    above = [OUT[c] for c in range(3) if rl_lo[c] > 1.0]
    said = f"{f3(rl)} with seed intervals " + ", ".join(f"{a:.3f}-{b:.3f}" for a, b in zip(rl_lo, rl_hi))
    if below:
        said += ": below 1 on " + ", ".join(below)
    if above:
        said += ("; " if below else ": ") + "above 1 on " + ", ".join(above)
    if not below and not above:
        said += ": none of them excludes 1"
    return said


class Folds:
    """Per fold: its rows and the baselines' MSE; per model, seed and fold: the network's MSE."""

    def __init__(self, runs, folds, seeds):
        self.folds, self.seeds = folds, seeds
        self.n = np.zeros(len(folds))
        self.base = {b: np.zeros((len(folds), 3)) for b in BASELINES}
        self.net = {m: np.zeros((len(seeds), len(folds), 3)) for m in MODELS}
        for j, k in enumerate(folds):
            for i, s in enumerate(seeds):
                ev = {m: load(runs, m, s, k) for m in MODELS}
                if len({ev[m]["n_scored"] for m in MODELS}) != 1:
                    sys.exit(f"tool.py velocity_state: fold {k} seed {s}: the models were scored on different rows")
                for m in MODELS:
                    self.net[m][i, j] = ev[m]["network"]["mse"]
                self.n[j] = ev["velocity"]["n_scored"]
                self.base["unicycle with slip"][j] = ev["velocity"]["unicycle_slip"]["mse"]
                self.base["first-order lag line"][j] = ev["velocity"]["lag_line"]["mse"]
        self.uni, self.lag = self.pool(self.base["unicycle with slip"]), self.pool(self.base["first-order lag line"])

    def pool(self, mse):
        """Row-weighted over the folds."""
        return (self.n[:, None] * mse).sum(0) / self.n.sum()

    def per_seed(self, m):
        return np.array([self.pool(self.net[m][i]) for i in range(len(self.seeds))])


def header(d):
    print("# Velocity-state models on the Warthog, held out by whole logging sessions\n")
    print(
        f"Leave one of the {len(d.folds)} logging sessions out: train on the other {len(d.folds) - 1}, score on the "
        f"held-out one ({int(d.n.sum())} rows over the folds: every row of a session that knows its previous rates). "
        f"Networks: 16 softplus units, body frame, training seeds {', '.join(map(str, d.seeds))}; `kinematic` reads "
        "the command (v, omega), `velocity` also the body velocity state (v_b, omega_b: the forward and heading rates "
        "measured over the step before), `residual` is the lag line (fitted on the training sessions) plus the "
        "same velocity-state network trained on what the line misses. Baselines fitted on the training sessions. MSE "
        "in the world frame "
        "(xdot, ydot, thetadot), pooled over the folds by rows; networks: mean over the seeds with its 95 % t "
        "interval.\n"
    )


def pooled_table(d):
    """The pooled table; returns each model's (ratio over the unicycle, over the lag line) with intervals."""
    print("## Pooled over the held-out sessions\n")
    print("| model | MSE (xdot, ydot, thetadot) | over the unicycle with slip | over the first-order lag line |")
    print("|---|---|---|---|")
    print(f"| unicycle with slip | {f3(d.uni, 4)} | 1 | {f3(d.uni / d.lag)} |")
    print(f"| first-order lag line | {f3(d.lag, 4)} | {f3(d.lag / d.uni)} | 1 |")

    def span(r):
        return ", ".join(f"{a:.3f} [{b:.3f}-{c:.3f}]" for a, b, c in zip(*r))

    ratios = {}
    for m in MODELS:
        per_seed = d.per_seed(m)
        mm, lo, hi = seed_interval(per_seed)
        ru, rl = seed_interval(per_seed / d.uni), seed_interval(per_seed / d.lag)
        ratios[m] = (ru, rl)
        label = "residual (lag line + network)" if m == "residual" else f"{m} network"
        print(f"| {label} | {f3(mm, 4)} | {span(ru)} | {span(rl)} |")
    return ratios


def per_session_table(d):
    print("\n## Per held-out session (networks: mean over the seeds)\n")
    print(
        "| session | rows | unicycle | lag line | kinematic network | velocity network | residual | velocity over lag "
        "line "
        "| residual over lag line |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for j, k in enumerate(d.folds):
        v, r = d.net["velocity"][:, j].mean(0), d.net["residual"][:, j].mean(0)
        ll = d.base["first-order lag line"][j]
        print(
            f"| {k} | {int(d.n[j])} | {f3(d.base['unicycle with slip'][j], 4)} | {f3(ll, 4)} | "
            f"{f3(d.net['kinematic'][:, j].mean(0), 4)} | {f3(v, 4)} | {f3(r, 4)} | {f3(v / ll)} | {f3(r / ll)} |"
        )


def targets(ratios):
    for m in ("velocity", "residual"):
        print(f"\n## The issue's prediction targets, for the {m} {'network' if m == 'velocity' else 'model'}\n")
        (ru, _, _), (rl, _, _) = ratios[m]
        checks = [
            ("heading-rate MSE <= 0.70 x the unicycle's", ru[2], 0.70),
            ("forward (xdot) MSE <= 0.95 x the unicycle's", ru[0], 0.95),
            ("lateral (ydot) MSE <= 0.95 x the unicycle's", ru[1], 0.95),
        ]
        checks += [(f"{o} MSE <= 1.02 x the lag line's", rl[c], 1.02) for c, o in enumerate(OUT)]
        for what, got, bound in checks:
            print(f"- {what}: {got:.3f} (mean over the seeds): {'met' if got <= bound else 'not met'}")


def plain_reading(d, ratios):
    share = (d.uni - d.lag) / (d.uni - d.per_seed("velocity").mean(0))
    (rk, rk_lo, rk_hi), _ = ratios["kinematic"]
    # The residual against the plain velocity network, paired by seed (the same folds and seeds).
    pr, pr_lo, pr_hi = seed_interval(d.per_seed("residual") / d.per_seed("velocity"))
    print(
        f"\nPlain reading. Of what the velocity network gains over the unicycle with slip, the first-order lag "
        f"line (two coefficients per channel) already has {f3(100 * share, 0)} % (xdot, ydot, thetadot). Over the "
        f"lag line the velocity network's ratio is {versus_lag(ratios, 'velocity')}; the residual's is "
        f"{versus_lag(ratios, 'residual')}. "
        f"The residual over the velocity network, paired by seed: {f3(pr)} ("
        + ", ".join(f"{a:.3f}-{b:.3f}" for a, b in zip(pr_lo, pr_hi))
        + f"). The kinematic network (the command only) is at {f3(rk)} of the unicycle ("
        + ", ".join(f"{a:.3f}-{b:.3f}" for a, b in zip(rk_lo, rk_hi))
        + ")."
    )


def main():
    if len(sys.argv) != 4 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) > 1 and sys.argv[1] in ("-h", "--help") else 2)
    runs, last, seeds = sys.argv[1], int(sys.argv[2]), [int(s) for s in sys.argv[3].split()]
    d = Folds(runs, list(range(last + 1)), seeds)
    header(d)
    ratios = pooled_table(d)
    per_session_table(d)
    targets(ratios)
    plain_reading(d, ratios)


if __name__ == "__main__":
    main()
