#!/usr/bin/python3
"""Compares `dropout_mpc predict` with PyTorch on the same weights, for the full network and for
the MC-dropout statistics. Exits 77 (CTest: skipped) with a printed reason where PyTorch is missing.

    test_torch_interop.py DROPOUT_MPC_EXE SOURCE_DIR WORK_DIR
"""
import csv
import json
import math
import os
import subprocess
import sys

try:
    import torch
except ImportError:
    print("SKIPPED: python3-torch is not installed (install it with scripts/setup.sh --with-torch)")
    sys.exit(77)

exe, src, work = sys.argv[1:4]
os.makedirs(work, exist_ok=True)
# The package: DMPC_PYTHON, which CTest sets (tests/CMakeLists.txt: this build's, or the Release build's).
sys.path.insert(0, os.environ["DMPC_PYTHON"])
from dropout_mpc import kinematics_map as km  # noqa: E402

torch.manual_seed(0)
failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print("FAIL:", msg)


for sites in ([0, 1], [1]):
    p = 0.2
    mods = ([torch.nn.Dropout(p)] if 0 in sites else []) + [torch.nn.Linear(5, 30), torch.nn.Sigmoid()]
    mods += ([torch.nn.Dropout(p)] if 1 in sites else []) + [torch.nn.Linear(30, 3)]
    net = torch.nn.Sequential(*mods).double()
    sd_path = os.path.join(work, f"model_{len(sites)}.pt")
    torch.save(net.state_dict(), sd_path)
    w_path = os.path.join(work, f"w_{len(sites)}.json")
    subprocess.run(
        [sys.executable, os.path.join(src, "scripts", "tool.py"), "export_torch", sd_path, w_path], check=True
    )
    with open(w_path) as f:
        check(json.load(f)["dropout"]["sites"] == sites, f"inferred sites {sites}")

    X = torch.rand(6, 5, dtype=torch.float64) * 4 - 2
    in_path = os.path.join(work, "in.csv")
    with open(in_path, "w") as f:
        f.write("x,y,theta,v,omega\n")
        for row in X.tolist():
            f.write(",".join(repr(v) for v in row) + "\n")
    K = 20000
    out_path = os.path.join(work, "out.csv")
    subprocess.run(
        [
            exe,
            "predict",
            "--weights",
            w_path,
            "--input",
            in_path,
            "--out",
            out_path,
            "--samples",
            str(K),
            "--seed",
            "1",
        ],
        check=True,
    )
    with open(out_path, newline="") as f:
        rows = list(csv.DictReader(f))

    net.eval()
    with torch.no_grad():
        full = net(X)
    net.train()
    with torch.no_grad():
        draws = torch.stack([net(X) for _ in range(K)])  # K x rows x 3
    mean, std = draws.mean(0), draws.std(0, unbiased=False)
    for r, row in enumerate(rows):
        for j, name in enumerate(["xdot", "ydot", "thetadot"]):
            ours = float(row[name])
            check(
                abs(ours - full[r, j].item()) <= 1e-12 * max(1.0, abs(ours)),
                f"sites {sites} row {r} {name}: full network {ours} vs torch {full[r, j].item()}",
            )
            # Two independent estimates of the same MC mean/std: difference within 6 standard errors.
            se = std[r, j].item() / math.sqrt(K)
            check(
                abs(float(row["mean_" + name]) - mean[r, j].item()) <= 6 * math.sqrt(2) * se + 1e-12,
                f"sites {sites} row {r} mean_{name}: {row['mean_' + name]} vs torch {mean[r, j].item()}",
            )
            check(
                abs(float(row["std_" + name]) / std[r, j].item() - 1) < 0.05,
                f"sites {sites} row {r} std_{name}: {row['std_' + name]} vs torch {std[r, j].item()}",
            )


def predict_body_map(tag, net, inputs, Z, columns, activation="tanh"):
    """Exports `net` (its activation, body frame, the named inputs), runs `predict` on the rows Z (written with
    `columns`) and checks its world-frame rates against PyTorch through python/dropout_mpc/kinematics_map.py.
    Returns predict's rows."""
    sd_path, w_path = os.path.join(work, f"model_{tag}.pt"), os.path.join(work, f"w_{tag}.json")
    torch.save(net.state_dict(), sd_path)
    subprocess.run(
        [
            sys.executable,
            os.path.join(src, "scripts", "tool.py"),
            "export_torch",
            sd_path,
            w_path,
            "--activation",
            activation,
            "--inputs",
            ",".join(inputs),
            "--outputs",
            ",".join(km.BODY),
        ],
        check=True,
    )
    in_path, out_path = os.path.join(work, f"in_{tag}.csv"), os.path.join(work, f"out_{tag}.csv")
    with open(in_path, "w") as f:
        f.write(",".join(columns) + "\n")
        for row in Z.tolist():
            f.write(",".join(repr(v) for v in row) + "\n")
    subprocess.run([exe, "predict", "--weights", w_path, "--input", in_path, "--out", out_path], check=True)
    with open(out_path, newline="") as f:
        rows = list(csv.DictReader(f))
    with torch.no_grad():
        ref = km.to_world(torch, net(km.features(torch, Z, inputs)), Z[:, 2], "body")
    for r, row in enumerate(rows):
        for j, name in enumerate(km.WORLD):
            ours = float(row[name])
            check(
                abs(ours - ref[r, j].item()) <= 1e-12 * max(1.0, abs(ours)),
                f"{tag} map row {r} {name}: predict {ours} vs torch {ref[r, j].item()}",
            )
    return rows


# The kinematics map: a body-frame network of (sin theta, cos theta, v, omega), evaluated in PyTorch
# through python/dropout_mpc/kinematics_map.py and by `predict` through the C++ map, at headings on both sides
# of the wrap and beyond it.
sincos = ["sin_theta", "cos_theta", "v", "omega"]
net = torch.nn.Sequential(torch.nn.Linear(4, 16), torch.nn.Tanh(), torch.nn.Linear(16, 3)).double()
Z = torch.rand(8, 5, dtype=torch.float64) * 4 - 2
Z[:, 2] = torch.tensor([math.pi - 1e-6, -math.pi + 1e-6, math.pi, 4.0, -4.0, 0.3, 7.0, -2.0], dtype=torch.float64)
rows = predict_body_map("body", net, sincos, Z, km.Z)
# Negative control: without the rotation, the same network disagrees with predict.
with torch.no_grad():
    unrotated = net(km.features(torch, Z, sincos))
check(
    max(abs(float(rows[r]["xdot"]) - unrotated[r, 0].item()) for r in range(len(rows))) > 1e-3,
    "the body-frame rotation is visible in predict's output",
)
# A velocity-state network (v, omega and the body velocity state v_b, omega_b), body frame: predict
# reads v_b, omega_b from a dataset's previous-rate columns, as the Python map does.
vin = ["v", "omega", "v_b", "omega_b"]
net = torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.Tanh(), torch.nn.Linear(8, 3)).double()
Zv = torch.rand(8, 7, dtype=torch.float64) * 4 - 2
rows = predict_body_map("velocity", net, vin, Zv, km.Z + km.VELOCITY)
# Negative control: with the velocity state zeroed, the same network disagrees with predict.
with torch.no_grad():
    blind = km.to_world(torch, net(km.features(torch, torch.cat([Zv[:, :5], 0 * Zv[:, 5:]], 1), vin)), Zv[:, 2], "body")
check(
    max(abs(float(rows[r]["thetadot"]) - blind[r, 2].item()) for r in range(len(rows))) > 1e-3,
    "the velocity state is visible in predict's output",
)
# Softplus (the smooth relu, issue 47): PyTorch's Softplus (beta 1) is the tool's, to the digit.
net = torch.nn.Sequential(torch.nn.Linear(2, 8), torch.nn.Softplus(), torch.nn.Linear(8, 3)).double()
predict_body_map("softplus", net, ["v", "omega"], Z, km.Z, "softplus")

# train_torch.py on a velocity-state dataset (the Warthog log with the previous rates): it trains on
# the rows that know them, the exported file carries their median step as its sample period,
# predict gives the checkpoint's rates, and `run` takes the file over (x, y, theta, v_b, omega_b).
ds = os.path.join(work, "wp.csv")
subprocess.run(
    [
        exe,
        "dataset",
        "--log",
        os.path.join(src, "data", "robot_logs", "warthog_grass.csv"),
        "--session-gap",
        "150",
        "--previous-rates",
        "--out",
        ds,
    ],
    check=True,
    stdout=subprocess.DEVNULL,
)
ck, wv = os.path.join(work, "velocity.pt"), os.path.join(work, "velocity.json")
subprocess.run(
    [
        sys.executable,
        os.path.join(src, "scripts", "tool.py"),
        "train_torch",
        "--data",
        ds,
        "--out",
        ck,
        "--export",
        wv,
        "--inputs",
        ",".join(vin),
        "--epochs",
        "3",
        "--hidden",
        "8",
        "--p",
        "0.05",
        "--sites",
        "1",
    ],
    check=True,
    stderr=subprocess.DEVNULL,
)
with open(ds, newline="") as f:
    known = [r for r in csv.DictReader(f) if r["prev_known"] == "1"]
with open(wv) as f:
    wj = json.load(f)
steps = sorted(float(r["dt"]) for r in known)
median = 0.5 * (steps[(len(steps) - 1) // 2] + steps[len(steps) // 2])
check(wj["inputs"] == vin, f"inputs of {wv}: {wj['inputs']}")
check(
    abs(wj["training"]["sample_period"] - median) < 1e-12,
    f"sample period {wj['training']['sample_period']} vs the known rows' median step {median}",
)
check(
    min(float(r["v"]) for r in known) <= wj["training"]["ranges"]["v"][0] < wj["training"]["ranges"]["v"][1],
    f"training.ranges.v {wj['training']['ranges']['v']}",
)
ckpt = torch.load(ck)
tnet = torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.Sigmoid(), torch.nn.Dropout(0.05), torch.nn.Linear(8, 3))
tnet = tnet.double()
tnet.load_state_dict(ckpt["state_dict"])
tnet.eval()
Zk = torch.tensor([[float(r[k]) for k in km.Z + km.VELOCITY] for r in known[:40]], dtype=torch.float64)
f64 = torch.float64
mx, sx = torch.tensor(ckpt["input_mean"], dtype=f64), torch.tensor(ckpt["input_std"], dtype=f64)
my, sy = torch.tensor(ckpt["output_mean"], dtype=f64), torch.tensor(ckpt["output_std"], dtype=f64)
with torch.no_grad():
    ref = km.to_world(torch, tnet((km.features(torch, Zk, vin) - mx) / sx) * sy + my, Zk[:, 2], "body")
sub = os.path.join(work, "wp_head.csv")
with open(ds, newline="") as f, open(sub, "w") as g:
    lines = f.readlines()
    g.write(lines[0])
    g.writelines(line for line in lines[1:] if line.split(",")[lines[0].strip().split(",").index("prev_known")] == "1")
pout = os.path.join(work, "wp_pred.csv")
subprocess.run([exe, "predict", "--weights", wv, "--input", sub, "--out", pout], check=True)
with open(pout, newline="") as f:
    prow = list(csv.DictReader(f))[:40]
err = max(abs(float(prow[r][n]) - ref[r, j].item()) for r in range(len(prow)) for j, n in enumerate(km.WORLD))
check(err < 1e-9, f"train_torch.py's velocity-state checkpoint vs predict on its export: max difference {err}")
run_dir = os.path.join(work, "velocity_run")
r = subprocess.run(
    [
        exe,
        "run",
        "--config",
        os.path.join(src, "configs", "warthog_point_goal.json"),
        "--weights",
        wv,
        "--set",
        "scenario.max_time=1",
        "--set",
        'controllers=["dropout_mpc"]',
        "--out",
        run_dir,
        "--force",
    ],
    cwd=src,
    capture_output=True,
    text=True,
)
check(r.returncode == 0, f"run with train_torch.py's velocity-state model: {r.stdout}{r.stderr}")
if r.returncode == 0:
    with open(os.path.join(run_dir, "dropout_mpc", "metrics.json")) as f:
        check(len(json.load(f)["terminal_cost"]["P"]) == 5, "the run's terminal weight is over the 5-state layout")

# The raw-heading feature wraps exactly as the C++ map does.
a = torch.tensor([math.pi, -math.pi, 4.0, -4.0, 0.5, 3 * math.pi], dtype=torch.float64)
w = km._wrap(torch, a)
check(
    bool(((w > -math.pi) & (w <= math.pi)).all()) and w[0].item() == math.pi and w[4].item() == 0.5,
    f"wrap to (-pi, pi]: {w.tolist()}",
)

if failures:
    print(f"torch interop: {len(failures)} check(s) failed")
    sys.exit(1)
print(
    "torch interop: predict matches PyTorch (full network exactly, MC-dropout mean/std statistically); "
    "train_torch.py trains a velocity-state model that predict and run take"
)
