"""Issue 22 probe (exploratory, not a product path): would a residual over the unicycle beat it?

    scripts/warthog_sessions.sh        # writes results/real_robot/warthog_sessions/runs/dataset.csv
    /usr/bin/python3 scripts/tool.py residual_probe results/real_robot/warthog_sessions/runs/dataset.csv

Leave one logging session out, as scripts/warthog_sessions.sh does, and compare on world-frame MSE
per output (xdot, ydot, thetadot), row-weighted over the 7 held-out sessions:
  unicycle         the unicycle with slip, s_v and s_omega fitted by least squares on the other sessions
                   (reproduces the report's unicycle row);
  plain relu128    body-frame rates of (v, omega), the shipped Warthog recipe's shape (128 relu, 100 epochs);
  resid relu128    the unicycle plus a network of (v, omega) trained on its body-frame residual;
  resid tanh16     the same with 16 tanh units and weight decay 1e-3.
The networks are trained here with numpy (Adam, batch 64, seed 0), not by `dropout_mpc train`: the
product has no residual-over-a-base model, and this measures whether one would be worth building.
A last section fits features of the command by least squares (no training noise): how much any
such function gains over the line across sessions; and a table of the forward speed over the
commanded one on straight rows, the earlier sessions against the last. About 20 s of CPU.
"""
import csv
import sys
import numpy as np
from dropout_mpc import fit_unicycle_slip


def to_world(B, c, s):
    return np.stack([c * B[:, 0] - s * B[:, 1], s * B[:, 0] + c * B[:, 1], B[:, 2]], 1)


class Data:
    """The dataset's columns: sessions S, heading th, command (v, w) and U, world-frame rates Yw and
    the same in the body frame Yb (c, s: the heading's cosine and sine)."""

    def __init__(self, path):
        rows = list(csv.DictReader(open(path)))
        D = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
        self.S = D["session"].astype(int)
        self.th, self.v, self.w = D["theta"], D["v"], D["omega"]
        self.Yw = np.stack([D["xdot"], D["ydot"], D["thetadot"]], 1)
        self.c, self.s = np.cos(self.th), np.sin(self.th)
        c, s, Yw = self.c, self.s, self.Yw
        self.Yb = np.stack([c * Yw[:, 0] + s * Yw[:, 1], -s * Yw[:, 0] + c * Yw[:, 1], Yw[:, 2]], 1)  # body frame
        self.U = np.stack([self.v, self.w], 1)

    def fit_uni(self, idx):
        """The library's least-squares slip fit (fit-plant's, evaluate's) on rows idx."""
        Yw = self.Yw
        return fit_unicycle_slip(self.th[idx], self.v[idx], self.w[idx], Yw[idx, 0], Yw[idx, 1], Yw[idx, 2])

    def uni(self, sv, sw, idx):
        return np.stack([sv * self.v[idx], 0 * self.v[idx], sw * self.w[idx]], 1)


def train_mlp(X, Y, H, act, epochs, lr, wd, seed):
    rng = np.random.default_rng(seed)
    mu, sd = X.mean(0), X.std(0) + 1e-9
    ym, ys = Y.mean(0), Y.std(0) + 1e-9
    Xn, Yn = (X - mu) / sd, (Y - ym) / ys
    W0 = rng.normal(0, 1 / np.sqrt(2), (2, H))
    b0 = np.zeros(H)
    W1 = rng.normal(0, 1 / np.sqrt(H), (H, 3))
    b1 = np.zeros(3)
    P = [W0, b0, W1, b1]
    m = [np.zeros_like(p) for p in P]
    vv = [np.zeros_like(p) for p in P]
    n = len(Xn)
    t = 0
    for ep in range(epochs):
        perm = rng.permutation(n)
        for i in range(0, n, 64):
            b = perm[i : i + 64]
            x, y = Xn[b], Yn[b]
            h = x @ P[0] + P[1]
            a = np.maximum(h, 0) if act == "relu" else np.tanh(h)
            o = a @ P[2] + P[3]
            g = 2 * (o - y) / len(b) / 3
            gW1 = a.T @ g
            gb1 = g.sum(0)
            ga = g @ P[2].T
            gh = ga * ((h > 0) if act == "relu" else (1 - a * a))
            gW0 = x.T @ gh
            gb0 = gh.sum(0)
            G = [gW0 + wd * P[0], gb0, gW1 + wd * P[2], gb1]
            t += 1
            for j in range(4):
                m[j] = 0.9 * m[j] + 0.1 * G[j]
                vv[j] = 0.999 * vv[j] + 0.001 * G[j] ** 2
                P[j] -= lr * (m[j] / (1 - 0.9**t)) / (np.sqrt(vv[j] / (1 - 0.999**t)) + 1e-8)

    def f(Xq):
        h = ((Xq - mu) / sd) @ P[0] + P[1]
        a = np.maximum(h, 0) if act == "relu" else np.tanh(h)
        return (a @ P[2] + P[3]) * ys + ym

    return f


def loso(d, predict):
    """Leave one session out: predict(tr, te, sv, sw) gives the body-frame rates of the rows te from
    the rows tr (sv, sw: the unicycle fitted on tr). Per-session world-frame MSE, and its row-weighted mean."""
    per = []
    for k in range(d.S.max() + 1):
        tr, te = d.S != k, d.S == k
        sv, sw = d.fit_uni(tr)
        per.append(((to_world(predict(tr, te, sv, sw), d.c[te], d.s[te]) - d.Yw[te]) ** 2).mean(0))
    per = np.array(per)
    return per, (per * np.bincount(d.S)[:, None]).sum(0) / len(d.S)


def resid(d, H, act, wd):
    def predict(tr, te, sv, sw):
        return d.uni(sv, sw, te) + train_mlp(d.U[tr], d.Yb[tr] - d.uni(sv, sw, tr), H, act, 100, 1e-3, wd, 0)(d.U[te])

    return predict


def least_squares(d, j, F):
    def predict(tr, te, sv, sw):
        B = d.uni(sv, sw, te)
        B[:, j] = F[te] @ np.linalg.lstsq(F[tr], d.Yb[tr, j], rcond=None)[0]
        return B

    return predict


def networks(d):
    """The unicycle, a plain network and two residuals over the unicycle, held out by session."""

    def plain(tr, te, sv, sw):
        return train_mlp(d.U[tr], d.Yb[tr], 128, "relu", 100, 1e-3, 0.0, 0)(d.U[te])

    res = {
        "unicycle": loso(d, lambda tr, te, sv, sw: d.uni(sv, sw, te)),
        "plain relu128": loso(d, plain),
        "resid relu128": loso(d, resid(d, 128, "relu", 0.0)),
        "resid tanh16": loso(d, resid(d, 16, "tanh", 1e-3)),
    }
    for name, (per, tot) in res.items():
        w_ = (per <= res["unicycle"][0] + 1e-15).sum(0)
        print(f"{name:16s} all {tot.round(4)}  sessions <= unicycle {w_}  s6 {per[-1].round(4)}")


def features(d):
    # How much could any function of the command gain over the line, across sessions? Least squares on
    # features of (v, omega), one body-frame output at a time (the others as the unicycle), the same
    # leave-one-session-out folds; no training noise, so these are the families' own held-out figures.
    v, w = d.v, d.w
    one = np.ones_like(v)
    FEATURES = [
        ("forward: v (the unicycle)", 0, [v]),
        ("forward: v, 1", 0, [v, one]),
        ("forward: v, |v|", 0, [v, abs(v)]),
        ("forward: v, v^3", 0, [v, v**3]),
        ("forward: v, omega, v omega", 0, [v, w, v * w]),
        ("forward: v, omega^2", 0, [v, w * w]),
        ("forward: v, |omega| v", 0, [v, abs(w) * v]),
        ("lateral: omega", 1, [w]),
        ("lateral: v omega", 1, [v * w]),
        ("lateral: 1", 1, [one]),
        ("turn: omega (the unicycle)", 2, [w]),
        ("turn: omega, 1", 2, [w, one]),
        ("turn: omega, omega^3", 2, [w, w**3]),
        ("turn: omega, |omega| omega", 2, [w, abs(w) * w]),
        ("turn: omega, |v| omega", 2, [w, abs(v) * w]),
    ]
    print("\nleast squares on features of the command, leave one session out (world-frame MSE, all rows):")
    for label, j, cols in FEATURES:
        print(f"  {label:30s} {loso(d, least_squares(d, j, np.stack(cols, 1)))[1].round(5)}")


def forward_response(d):
    # Do the sessions share one forward response? The measured body-frame forward speed over the
    # commanded one, on nearly straight rows (|omega| < 0.3 rad/s), by commanded speed: the earlier
    # sessions (on the full log, 0-5: the shipped model's training sessions) against the last.
    print("\nforward speed / commanded speed, |omega| < 0.3, by commanded v (rows, mean ratio):")
    S, v, w, Yb = d.S, d.v, d.w, d.Yb
    last = S.max()
    print(f"  v bin           sessions 0-{last - 1}      session {last}")
    edges = [-1.0, -0.7, -0.5, -0.3, -0.1, 0.1, 0.3, 0.5, 0.7, 1.0, 1.3, 1.7]
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (v >= lo) & (v < hi) & (abs(w) < 0.3)
        cells = []
        for sel in (m & (S < last), m & (S == last)):
            cells.append(f"{sel.sum():4d} {np.mean(Yb[sel, 0] / v[sel]):6.3f}" if sel.sum() else "   0    -  ")
        print(f"  [{lo:5.1f}, {hi:5.1f})  {cells[0]:>14s}  {cells[1]:>14s}")


def main():
    if any(a in ("-h", "--help") for a in sys.argv[1:]):
        print(__doc__.strip())
        sys.exit(0)
    d = Data(sys.argv[1])
    networks(d)
    features(d)
    forward_response(d)


if __name__ == "__main__":
    main()
