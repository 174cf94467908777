"""The report of scripts/warthog_sessions.sh: the Warthog recipes with each logging session held out.

    tool.py warthog_sessions OUT LAST SEEDS
"""
import csv
import json
import sys
import numpy as np
from dropout_mpc.stats import t_interval  # the seeds' 95 % t interval


NAMES = {
    "body16": "body frame, 16 softplus (shipped since issue 47)",
    "relu16": "body frame, 16 relu (shipped from issue 22 to issue 47)",
    "body128": "body frame, 128 relu (before)",
    "theta": "theta, v, omega (before issue 22)",
    "uni": "unicycle with slip",
}
RECIPES = ("body16", "relu16", "body128", "theta")


def f3(x, p=3):
    return ", ".join(f"{q:.{p}f}" for q in x)


def column(rows, k):
    return np.array([float(r[k]) for r in rows])


class Study:
    """The runs directory, the seeds, the last session, and the dataset's columns."""

    def __init__(self, out, last, seeds):
        self.out, self.last, self.seeds = out, last, seeds
        self.rows = list(csv.DictReader(open(f"{out}/dataset.csv")))
        self.s = np.array([int(r["session"]) for r in self.rows])
        self.v, self.w, self.th = (column(self.rows, k) for k in ("v", "omega", "theta"))
        self.Y = np.stack([column(self.rows, k) for k in ("xdot", "ydot", "thetadot")], 1)
        # the unicycle with slip fitted on sessions 0..last-1 (the shipped model's training sessions)
        self.fit = json.load(open(f"{out}/outer_body16_s0_k{last}.eval.json"))["unicycle_slip"]

    def pooled(self, tag, recipe, seed, folds):
        """Row-weighted test MSE over the folds, for the network and the unicycle fitted on the same rows."""
        net, uni, n = np.zeros(3), np.zeros(3), 0
        per = []
        for k in folds:
            e = json.load(open(f"{self.out}/{tag}_{recipe}_s{seed}_k{k}.eval.json"))
            m = e["n_scored"]
            a, b = np.array(e["network"]["mse"]), np.array(e["unicycle_slip"]["mse"])
            net, uni, n = net + m * a, uni + m * b, n + m
            per.append((k, m, a, b))
        return net / n, uni / n, per

    def unicycle(self, a, b, m):
        """World-frame rates of the unicycle with slip (slip_v a, slip_omega b) on rows m."""
        v, w, th = self.v, self.w, self.th
        return np.stack([a * v[m] * np.cos(th[m]), a * v[m] * np.sin(th[m]), b * w[m]], 1)


def spread(x):
    x = np.asarray(x)
    return f"{x.mean():.4f} [{x.min():.4f}, {x.max():.4f}]"


def ratio_ci(r):
    m, lo, hi = t_interval(r)
    return f"{m:.3f} [{lo:.3f}, {hi:.3f}]"


def table(st, tag, recipes, folds, title):
    print(
        f"| {title} | xdot | ydot | thetadot | network / unicycle (xdot, ydot, thetadot) | seeds at or below the "
        "unicycle |"
    )
    print("|---|---|---|---|---|---|")
    uni = None
    for rc in recipes:
        runs = [st.pooled(tag, rc, s, folds) for s in st.seeds]
        nets = np.array([r[0] for r in runs])
        uni = runs[0][1]
        ratios = nets / uni
        below = [int((nets[:, j] <= uni[j]).sum()) for j in range(3)]
        print(
            f"| {NAMES[rc]} | "
            + " | ".join(spread(nets[:, j]) for j in range(3))
            + " | "
            + ", ".join(ratio_ci(ratios[:, j]) for j in range(3))
            + f" | {below[0]}, {below[1]}, {below[2]} of {len(st.seeds)} |"
        )
    print(f"| {NAMES['uni']} | " + " | ".join(f"{u:.4f}" for u in uni) + " | 1 | |")


def recipes(st):
    """Sections 1 and 2: the recipe choice on sessions 0..last-1, and every session held out."""
    last, sd = st.last, ", ".join(str(s) for s in st.seeds)
    print("# Warthog: leave one logging session out (issue 22)\n")
    print(
        f"MSE per output (xdot, ydot, thetadot; (m/s)^2, (rad/s)^2), row-weighted over the held-out sessions. Each "
        f"recipe is trained with seeds {sd}: a figure is the mean over the seeds [min, max]; the ratio to the unicycle "
        "with slip (fitted by least squares on the same training sessions) is the mean over the seeds [95 % t interval "
        "over the seeds]. The interval is the spread of training, not of which sessions were logged.\n"
    )
    print(f"## 1. Recipe choice, on sessions 0-{last - 1} only\n")
    print(
        f"Leave one of sessions 0-{last - 1} out, train on the other {last - 1}; session {last} is not read. This "
        f"chose 16 units over 128 (issue 22, with relu units), before session {last} was looked at with it. Issue "
        "47 made the units softplus (relu's kinks stall the MPC's solver) and keeps the choice.\n"
    )
    table(st, "inner", ["relu16", "body128"], range(last), "recipe")
    print(f"\n## 2. Leave one session out, all {last + 1} sessions\n")
    table(st, "outer", list(RECIPES), range(last + 1), "recipe")
    print("\nPer session, seed 0 (the shipped seed):\n")
    print("| held-out session | test rows | " + " | ".join(NAMES[r] for r in (*RECIPES, "uni")) + " |")
    print("|---|---|---|---|---|---|---|")
    per = {rc: st.pooled("outer", rc, 0, range(last + 1))[2] for rc in RECIPES}

    def f(m):
        return ", ".join(f"{v:.4f}" for v in m)

    for i in range(last + 1):
        k, m, a, b = per["body16"][i]
        print(
            f"| {k} | {m} | {f(a)} | {f(per['relu16'][i][2])} | {f(per['body128'][i][2])} | {f(per['theta'][i][2])} "
            f"| {f(b)} |"
        )
    print(f"\nSession {last} alone (held out from training and from the recipe choice):\n")
    table(st, "outer", list(RECIPES), [last], "recipe")


def inside_and_outside(st):
    """Section 3: session `last` inside and outside the training sessions' command range (the shipped model)."""
    last, s, v, w, Y = st.last, st.s, st.v, st.w, st.Y
    pred = list(csv.DictReader(open(f"{st.out}/shipped_pred.csv")))
    P = np.stack([column(pred, k) for k in ("xdot", "ydot", "thetadot")], 1)
    tr = s < last
    sv, sw = st.fit["slip_v"], st.fit["slip_omega"]
    U = st.unicycle(sv, sw, slice(None))
    te = s == last
    inside = te & (v >= v[tr].min()) & (v <= v[tr].max()) & (w >= w[tr].min()) & (w <= w[tr].max())
    print(f"\n## 3. Session {last}: inside and outside the training sessions' commands\n")
    print(
        f"The shipped `data/warthog_mlp.json` (trained on sessions 0-{last - 1}, seed 0) on session {last}. The "
        "training "
        f"sessions command v in [{v[tr].min():.2f}, {v[tr].max():.2f}] m/s and omega in [{w[tr].min():.2f}, "
        f"{w[tr].max():.2f}] rad/s; session {last} commands v in [{v[te].min():.2f}, {v[te].max():.2f}] and omega in "
        f"[{w[te].min():.2f}, {w[te].max():.2f}]. The unicycle with slip is `evaluate`'s fit on the training "
        f"sessions (slip_v {sv:.3f}, slip_omega {sw:.3f}). MSE per output, and "
        "the network's MSE over the unicycle's:\n"
    )
    print("| rows of session | rows | network | unicycle with slip | network / unicycle |")
    print("|---|---|---|---|---|")
    for name, m in (("all", te), ("command inside the training range", inside), ("command outside it", te & ~inside)):
        mn, mu = ((P[m] - Y[m]) ** 2).mean(0), ((U[m] - Y[m]) ** 2).mean(0)
        print(f"| {name} | {int(m.sum())} | {f3(mn, 4)} | {f3(mu, 4)} | {f3(mn / mu, 3)} |")


def left_to_learn(st):
    """Section 4's table: the unicycle on the held-out session itself, the seeds' average, and an
    interval over which sessions were logged."""
    last, seeds, s, Y, sd = st.last, st.seeds, st.s, st.Y, ", ".join(str(x) for x in st.seeds)
    print("\n## 4. What is left to learn\n")
    folds = range(last + 1)
    # Squared-error sums per fold (row), for the unicycle and for each seed (column) of the network.
    per_seed = [st.pooled("outer", "body16", sd_, folds)[2] for sd_ in seeds]
    n_k = np.array([m for _, m, _, _ in per_seed[0]])
    uni_k = np.array([m * b for _, m, _, b in per_seed[0]])
    net_k = np.array([[m * a for _, m, a, _ in p_] for p_ in per_seed]).transpose(1, 0, 2)

    own = np.zeros(3)
    for k in folds:
        ev = json.load(open(f"{st.out}/in_sample_k{k}.eval.json"))
        if not ev["baselines_fitted_on"].startswith("the scored rows"):
            sys.exit(
                f"warthog_sessions.sh: session {k}: the in-sample unicycle was fitted on {ev['baselines_fitted_on']}"
            )
        own += ev["n_scored"] * np.array(ev["unicycle_slip"]["mse"])
    avg = np.zeros(3)
    for k in folds:
        m = s == k
        preds = []
        for sd_ in seeds:
            pr = list(csv.DictReader(open(f"{st.out}/outer_body16_s{sd_}_k{k}.pred.csv")))
            preds.append(np.stack([column(pr, c) for c in ("xdot", "ydot", "thetadot")], 1)[m])
        avg += ((np.mean(preds, 0) - Y[m]) ** 2).sum(0)
    uni_all = uni_k.sum(0)
    rng = np.random.default_rng(0)
    draws = rng.integers(0, last + 1, size=(20000, last + 1))
    boot = net_k.mean(1)[draws].sum(1) / uni_k[draws].sum(1)
    lo, hi = np.percentile(boot, 2.5, 0), np.percentile(boot, 97.5, 0)
    print(
        "MSE over the held-out sessions (xdot, ydot, thetadot), against the unicycle with slip fitted on the "
        "training sessions:\n"
    )
    print("| model | MSE | over the unicycle |")
    print("|---|---|---|")
    print(f"| unicycle with slip fitted on the training sessions | {f3(uni_all / n_k.sum(), 4)} | 1 |")
    print(
        f"| unicycle with slip fitted on the held-out session itself (what a command-only line could reach) | "
        f"{f3(own / n_k.sum(), 4)} | {f3(own / uni_all)} |"
    )
    print(
        f"| body frame, 16 softplus, mean over seeds {sd} | {f3(net_k.mean(1).sum(0) / n_k.sum(), 4)} | "
        f"{f3(net_k.mean(1).sum(0) / uni_all)} [95 % interval over which sessions were logged: "
        + ", ".join(f"{l_:.3f}-{h_:.3f}" for l_, h_ in zip(lo, hi))
        + "] |"
    )
    print(
        f"| average of the {len(seeds)} seeds' predictions (one network of {len(seeds)} x 16 units) | "
        f"{f3(avg / n_k.sum(), 4)} | {f3(avg / uni_all)} |"
    )


def autocorrelation(st):
    """Section 4's close: the forward rate's residual from the unicycle, along consecutive examples."""
    s, Y, th, v = st.s, st.Y, st.th, st.v
    print(
        "\nThe session interval resamples the held-out sessions with replacement (20,000 draws). Consecutive "
        "examples of one segment (the next pose is the one the difference quotient reached): the body-frame forward "
        f"rate's residual from the unicycle fitted on sessions 0-{st.last - 1} and its autocorrelation:\n"
    )
    dp = np.stack([column(st.rows, "x"), column(st.rows, "y")], 1)
    step = dp[1:] - dp[:-1]
    speed = np.linalg.norm(Y[:-1, :2], axis=1)
    dt_ = np.linalg.norm(step, axis=1) / np.maximum(speed, 1e-12)
    adj = (
        (speed > 1e-9)
        & (dt_ > 0.02)
        & (dt_ < 0.26)
        & (s[1:] == s[:-1])
        & (np.linalg.norm(step - Y[:-1, :2] * dt_[:, None], axis=1) < 1e-4 + 1e-3 * np.linalg.norm(step, axis=1))
    )
    vx = np.cos(th) * Y[:, 0] + np.sin(th) * Y[:, 1]
    res = vx - st.fit["slip_v"] * v
    acf = []
    for lag in (1, 2, 5, 10):
        ok = np.array([adj[i : i + lag].all() for i in range(len(adj) - lag + 1)])
        acf.append(f"{np.corrcoef(res[:-lag][ok], res[lag:][ok])[0, 1]:.2f} at lag {lag}")
    print(
        f"- {int(adj.sum())} of {len(s)} examples follow one in the same segment; the residual's autocorrelation is "
        + ", ".join(acf)
        + "."
    )
    print(
        "- What a velocity state adds, held out by session: `results/real_robot/velocity_state/report.md` "
        "(`scripts/velocity_state.sh`: the same folds and seeds, every model side by side per held-out session: the "
        "unicycle with slip, the first-order lag line of `evaluate`, the kinematic network, a velocity-state network "
        "and a residual on the lag line)."
    )


def main():
    st = Study(sys.argv[1], int(sys.argv[2]), [int(s) for s in sys.argv[3].split()])
    recipes(st)
    inside_and_outside(st)
    left_to_learn(st)
    autocorrelation(st)


if __name__ == "__main__":
    main()
