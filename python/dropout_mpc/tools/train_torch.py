#!/usr/bin/python3
"""Trains the paper's network in PyTorch on a dataset CSV (x,y,theta,v,omega,xdot,ydot,thetadot).

    /usr/bin/python3 scripts/tool.py train_torch --data data/jackal_sim.csv --out model.pt \
        [--export W.json] [--inputs v,omega] [--frame body] [--epochs 600] [--hidden 30] [--p 0.2] \
        [--sites 0,1] [--lr 1e-3] [--batch 64] [--seed 0]

--inputs and --frame choose the kinematics map (python/dropout_mpc/kinematics_map.py, the same as `dropout_mpc
train`'s "inputs" and "frame"): the default is the shipped model's, body-frame rates of (v, omega);
--inputs x,y,theta,v,omega --frame world is the raw-heading network of files before issue 22.

The recipe follows the paper (and `dropout_mpc train`): seeded 80/20 split, input and output
standardisation fitted on the training split, Sequential(Dropout, Linear, Sigmoid, Dropout,
Linear), Adam, MSE on the standardised outputs. --sites picks where dropout sits (0 = on the
input, 1 = on the hidden layer). The checkpoint holds the state dict, the scaling and the
architecture, so scripts/tool.py export_torch turns it into a weights file; --export does that at once.
The two trainers use different random streams, so their weights differ; their recipes do not.
"""
import argparse
import csv
import sys

try:
    import torch
except ImportError:  # pragma: no cover
    sys.exit("tool.py train_torch: PyTorch is not installed (Debian: scripts/setup.sh --with-torch)")

from .. import kinematics_map as km


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--export")
    ap.add_argument("--inputs", default="v,omega")
    ap.add_argument("--frame", choices=["world", "body"], default="body")
    ap.add_argument("--epochs", type=int, default=600)
    ap.add_argument("--hidden", type=int, default=30)
    ap.add_argument("--p", type=float, default=0.2)
    ap.add_argument("--sites", default="0,1")
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    return ap.parse_args()


def load(a):
    """The dataset's rows (those a velocity-state model can read), the inputs and outputs, the raw
    state-and-command tensor Zr and the network's features X and targets Y."""
    with open(a.data, newline="") as f:
        rows = list(csv.DictReader(f))
    inputs = a.inputs.split(",")
    outputs = km.BODY if a.frame == "body" else km.WORLD
    try:
        km.check(inputs, outputs)
    except ValueError as e:
        sys.exit(f"tool.py train_torch: --inputs: {e}")
    zcols = km.Z + (km.VELOCITY if km.has_velocity(inputs) else [])
    if km.has_velocity(inputs):
        if "prev_known" not in rows[0]:
            sys.exit(
                f"tool.py train_torch: {a.data}: the inputs v_b, omega_b read the previous rates: make the dataset "
                "with `dataset --previous-rates`"
            )
        rows = [r for r in rows if r["prev_known"] == "1"]  # as `train`: the rows that know them
    Zr = torch.tensor([[float(r[k]) for k in zcols] for r in rows], dtype=torch.float64)
    R = torch.tensor([[float(r[k]) for k in km.WORLD] for r in rows], dtype=torch.float64)
    return rows, inputs, outputs, Zr, km.features(torch, Zr, inputs), km.to_network(torch, R, Zr[:, 2], a.frame)


def network(a, n_inputs, sites):
    """One sigmoid hidden layer, dropout before and/or after it as `sites` says."""
    mods = []
    if 0 in sites:
        mods.append(torch.nn.Dropout(a.p))
    mods += [torch.nn.Linear(n_inputs, a.hidden), torch.nn.Sigmoid()]
    if 1 in sites:
        mods.append(torch.nn.Dropout(a.p))
    mods.append(torch.nn.Linear(a.hidden, 3))
    return torch.nn.Sequential(*mods).double()


def fit(a, net, Zx, Zy, tr, te):
    """Adam on the MSE over the training rows, the scaled test MSE printed ten times."""
    opt = torch.optim.Adam(net.parameters(), lr=a.lr)
    loss_fn = torch.nn.MSELoss()
    for epoch in range(1, a.epochs + 1):
        net.train()
        order = tr[torch.randperm(len(tr))]
        for i in range(0, len(order), a.batch):
            b = order[i : i + a.batch]
            opt.zero_grad()
            loss = loss_fn(net(Zx[b]), Zy[b])
            loss.backward()
            opt.step()
        if epoch % max(1, a.epochs // 10) == 0 or epoch == a.epochs:
            net.eval()
            with torch.no_grad():
                test = loss_fn(net(Zx[te]), Zy[te]).item()
            print(f"tool.py train_torch: epoch {epoch}/{a.epochs} test MSE {test:.4g} (scaled)", file=sys.stderr)
    net.eval()


def main():
    a = parse_args()
    torch.manual_seed(a.seed)
    rows, inputs, outputs, Zr, X, Y = load(a)
    perm = torch.randperm(len(X))
    n_test = max(1, round(0.2 * len(X)))
    tr, te = perm[n_test:], perm[:n_test]
    mx, sx = X[tr].mean(0), X[tr].std(0, unbiased=False).clamp_min(1e-12)
    my, sy = Y[tr].mean(0), Y[tr].std(0, unbiased=False).clamp_min(1e-12)
    Zx, Zy = (X - mx) / sx, (Y - my) / sy
    sites = [int(s) for s in a.sites.split(",") if s]
    net = network(a, len(inputs), sites)
    fit(a, net, Zx, Zy, tr, te)
    with torch.no_grad():
        pred = net(Zx[te]) * sy + my
        mse = ((pred - Y[te]) ** 2).mean(0).tolist()
    ckpt = {
        "state_dict": net.state_dict(),
        "p": a.p,
        "sites": sites,
        "activation": "sigmoid",
        "inputs": inputs,
        "outputs": outputs,
        "input_mean": mx.tolist(),
        "input_std": sx.tolist(),
        "output_mean": my.tolist(),
        "output_std": sy.tolist(),
        "training": {
            "trainer": "scripts/tool.py train_torch",
            "data": a.data,
            "epochs": a.epochs,
            "seed": a.seed,
            "test_mse": mse,
        },
    }
    # As `train` writes them: the training split's box of the state and command (for
    # mpc.input_bounds = "model_range") and, for a velocity-state model, the median step of the rows
    # it reads, the period its velocity state relaxes at.
    box = {"rows": "the training split"}
    for j, name in enumerate(km.Z):
        box[name] = [Zr[tr, j].min().item(), Zr[tr, j].max().item()]
    ckpt["training"]["ranges"] = box
    if km.has_velocity(inputs):
        steps = sorted(float(r["dt"]) for r in rows)
        n = len(steps)
        ckpt["training"]["sample_period"] = steps[n // 2] if n % 2 else 0.5 * (steps[n // 2 - 1] + steps[n // 2])
    torch.save(ckpt, a.out)
    print(f"tool.py train_torch: wrote {a.out}; test MSE per output {mse}", file=sys.stderr)
    if a.export:
        import json
        from .export_torch import export

        with open(a.export, "w") as f:
            json.dump(export(ckpt), f, indent=1)
            f.write("\n")
        print(f"tool.py train_torch: exported {a.export}", file=sys.stderr)


if __name__ == "__main__":
    main()
