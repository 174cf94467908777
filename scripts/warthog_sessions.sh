#!/usr/bin/env bash
# Issue 22: does the Warthog model generalize to a logging session it has never seen?
# Leave one session out: data/robot_logs/warthog_grass.csv split into its 7 sessions (a step
# longer than 150 s starts a new one: `dataset --session-gap 150`); for each session k, train on
# the other six and evaluate on k, with
#   body   configs/train_warthog.json (the shipped recipe: body-frame rates of (v, omega))
#   theta  configs/train_warthog_theta.json (the recipe before issue 22: theta, v, omega, 9 rotated copies)
# against the unicycle with slip fitted on the same six sessions (`evaluate`).
#   results/real_robot/warthog_sessions/report.md  (committed; the script states its date, commit and run time)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null
scripts/build.sh >/dev/null
exe=./build/dropout_mpc
out=results/real_robot/warthog_sessions/runs
rm -rf "$out"
mkdir -p "$out"
start=$(date +%s)
$exe dataset --log data/robot_logs/warthog_grass.csv --session-gap 150 --out "$out/dataset.csv" > "$out/dataset.txt" 2>&1
sessions=$(/usr/bin/python3 -c "import csv,sys; print(max(int(r['session']) for r in csv.DictReader(open(sys.argv[1]))))" "$out/dataset.csv")
for k in $(seq 0 "$sessions"); do
  for m in body:configs/train_warthog.json theta:configs/train_warthog_theta.json; do
    name=${m%%:*}
    /usr/bin/python3 -c "import json,sys; c=json.load(open(sys.argv[1])); c['test_sessions']=[int(sys.argv[2])]; json.dump(c, open(sys.argv[3],'w'))" \
      "${m#*:}" "$k" "$out/${name}_$k.cfg.json"
    $exe train --data "$out/dataset.csv" --config "$out/${name}_$k.cfg.json" --out "$out/${name}_$k.json" > /dev/null 2>&1
    $exe evaluate --weights "$out/${name}_$k.json" --data "$out/dataset.csv" --out "$out/${name}_$k.eval.json" > /dev/null
  done
done
# The shipped model (trained on sessions 0-5, session 6 held out) on every row, for the split of
# session 6 by whether its command lies inside the training sessions' range.
$exe predict --weights data/warthog_mlp.json --input "$out/dataset.csv" --out "$out/shipped_pred.csv" > /dev/null
elapsed=$(( $(date +%s) - start ))
/usr/bin/python3 - "$out" "$sessions" "$elapsed" <<'PY' | tee results/real_robot/warthog_sessions/report.md
import datetime, json, subprocess, sys
out, last, elapsed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
print("# Warthog: leave one logging session out (issue 22)\n")
print(f"`scripts/warthog_sessions.sh`, run {datetime.date.today()} at commit {commit}, {elapsed} s on this 2-core "
      "machine. Each row: trained on the other sessions, tested on this one (whole); MSE per output "
      "(xdot, ydot, thetadot; (m/s)^2, (rad/s)^2); the unicycle with slip fitted on the same training sessions.\n")
print("| held-out session | test rows | body (v, omega) | theta, v, omega (before issue 22) | unicycle with slip |")
print("|---|---|---|---|---|")
wins = {"body": [0, 0, 0], "theta": [0, 0, 0]}
tot = {"body": [0.0] * 3, "theta": [0.0] * 3, "uni": [0.0] * 3}
rows = 0
for k in range(last + 1):
    b = json.load(open(f"{out}/body_{k}.eval.json"))
    t = json.load(open(f"{out}/theta_{k}.eval.json"))
    n = b["n_test"]
    rows += n
    mb, mt, mu = b["network"]["test_mse"], t["network"]["test_mse"], b["unicycle_slip"]["test_mse"]
    for j in range(3):
        wins["body"][j] += mb[j] <= mu[j]
        wins["theta"][j] += mt[j] <= mu[j]
        tot["body"][j] += n * mb[j]
        tot["theta"][j] += n * mt[j]
        tot["uni"][j] += n * mu[j]
    f = lambda m: ", ".join(f"{v:.4f}" for v in m)
    print(f"| {k} | {n} | {f(mb)} | {f(mt)} | {f(mu)} |")
g = lambda key: ", ".join(f"{v / rows:.4f}" for v in tot[key])
print(f"| all, row-weighted | {rows} | {g('body')} | {g('theta')} | {g('uni')} |")
print(f"\nSessions where the network's MSE is at most the unicycle's (xdot, ydot, thetadot), of {last + 1}: "
      f"body {wins['body']}, theta {wins['theta']}.")

# Session 6 inside and outside the training sessions' command range (the shipped model).
import csv
import numpy as np
rows_ = list(csv.DictReader(open(f"{out}/dataset.csv")))
pred = list(csv.DictReader(open(f"{out}/shipped_pred.csv")))
col = lambda rs, k: np.array([float(r[k]) for r in rs])  # noqa: E731
s = np.array([int(r["session"]) for r in rows_])
v, w, th = col(rows_, "v"), col(rows_, "omega"), col(rows_, "theta")
Y = np.stack([col(rows_, k) for k in ("xdot", "ydot", "thetadot")], 1)
P = np.stack([col(pred, k) for k in ("xdot", "ydot", "thetadot")], 1)
tr = s < last
a = np.concatenate([v[tr] * np.cos(th[tr]), v[tr] * np.sin(th[tr])])
sv = a @ np.concatenate([Y[tr, 0], Y[tr, 1]]) / (a @ a)
sw = w[tr] @ Y[tr, 2] / (w[tr] @ w[tr])
U = np.stack([sv * v * np.cos(th), sv * v * np.sin(th), sw * w], 1)
te = s == last
inside = te & (v >= v[tr].min()) & (v <= v[tr].max()) & (w >= w[tr].min()) & (w <= w[tr].max())
print(f"\n## Session {last}: inside and outside the training sessions' commands\n")
print(f"The shipped `data/warthog_mlp.json` (body frame, trained on sessions 0-{last - 1}) on session {last}. The training "
      f"sessions command v in [{v[tr].min():.2f}, {v[tr].max():.2f}] m/s and omega in [{w[tr].min():.2f}, "
      f"{w[tr].max():.2f}] rad/s; session {last} commands v in [{v[te].min():.2f}, {v[te].max():.2f}] and omega in "
      f"[{w[te].min():.2f}, {w[te].max():.2f}]. The unicycle with slip is fitted by least squares on the training "
      f"sessions (slip_v {sv:.3f}, slip_omega {sw:.3f}; its 'all' row reproduces `evaluate`'s). MSE per output, and "
      "the network's MSE over the unicycle's:\n")
print("| rows of session | rows | network | unicycle with slip | network / unicycle |")
print("|---|---|---|---|---|")
for name, m in (("all", te), ("command inside the training range", inside), ("command outside it", te & ~inside)):
    mn, mu = ((P[m] - Y[m]) ** 2).mean(0), ((U[m] - Y[m]) ** 2).mean(0)
    f3 = lambda x, p=4: ", ".join(f"{q:.{p}f}" for q in x)  # noqa: E731
    print(f"| {name} | {int(m.sum())} | {f3(mn)} | {f3(mu)} | {f3(mn / mu, 3)} |")
PY
