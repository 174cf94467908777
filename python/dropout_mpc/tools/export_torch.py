#!/usr/bin/python3
"""Turns a PyTorch MLP into a dropout-mpc-mlp/1 weights file.

    /usr/bin/python3 scripts/tool.py export_torch MODEL.pt OUT.json [--p 0.2] [--sites 0,1]
        [--activation sigmoid] [--inputs x,y,theta,v,omega] [--outputs xdot,ydot,thetadot]

--inputs and --outputs name the kinematics map (python/dropout_mpc/kinematics_map.py): features among
x, y, theta, v, omega, sin_theta, cos_theta, and world-frame (xdot,ydot,thetadot) or body-frame
(xdot_body,ydot_body,thetadot) outputs. Without them, a train_torch.py checkpoint's own names are
used; a plain state dict defaults to the raw-heading names of older files, (x, y, theta, v, omega)
-> (xdot, ydot, thetadot), or to the body-frame (v, omega) model for a 2-input network.

MODEL.pt is either the state dict of a torch.nn.Sequential such as
    Sequential(Dropout(p), Linear(5, 30), Sigmoid(), Dropout(p), Linear(30, 3))
or the checkpoint written by scripts/tool.py train_torch (a dict with "state_dict", the scaling and
the architecture). The Linear layers are taken in the order of their Sequential index. Without
--sites, a dropout site is inferred wherever a Linear layer is preceded by a parameter-free
module pair (Dropout at index 0, or activation + Dropout between two Linear layers).
"""
import argparse
import json
import sys

from .. import kinematics_map as km

try:
    import torch
except ImportError:  # pragma: no cover
    sys.exit("tool.py export_torch: PyTorch is not installed (Debian: scripts/setup.sh --with-torch)")


def linear_layers(state_dict):
    """[(sequential_index, weight, bias)] sorted by index."""
    layers = {}
    for key, value in state_dict.items():
        parts = key.split(".")
        if len(parts) < 2 or parts[-1] not in ("weight", "bias"):
            continue
        index = int(parts[-2]) if parts[-2].isdigit() else parts[-2]
        layers.setdefault(index, {})[parts[-1]] = value.detach().to(torch.float64).cpu()
    out = []
    for index in sorted(layers):
        d = layers[index]
        if "weight" not in d or d["weight"].dim() != 2:
            continue
        out.append((index, d["weight"], d.get("bias", torch.zeros(d["weight"].shape[0], dtype=torch.float64))))
    if not out:
        sys.exit("tool.py export_torch: no Linear layers (2-D '<index>.weight' tensors) in the state dict")
    return out


def infer_sites(layers):
    sites = []
    prev = None
    for k, (index, _, _) in enumerate(layers):
        if (k == 0 and index == 1) or (k > 0 and isinstance(index, int) and index - prev == 3):
            sites.append(k)
        prev = index
    return sites


def export(obj, p=None, sites=None, activation=None, inputs=None, outputs=None):
    meta = {}
    if isinstance(obj, dict) and "state_dict" in obj:
        meta = obj
        state_dict = obj["state_dict"]
    else:
        state_dict = obj
    layers = linear_layers(state_dict)
    n_in, n_out = layers[0][1].shape[1], layers[-1][1].shape[0]
    p = p if p is not None else meta.get("p", 0.2)
    sites = sites if sites is not None else meta.get("sites", infer_sites(layers))
    activation = activation or meta.get("activation", "sigmoid")
    two = n_in == 2 and n_out == 3
    inputs = inputs or meta.get("inputs", ["v", "omega"] if two else ["x", "y", "theta", "v", "omega"][:n_in])
    outputs = outputs or meta.get("outputs", km.BODY if two else km.WORLD[:n_out])
    if len(inputs) != n_in:
        sys.exit(f"tool.py export_torch: --inputs: {len(inputs)} names for a network of {n_in} inputs")
    if list(outputs) in (km.WORLD, km.BODY):  # a kinematics model: its names must be the map's
        try:
            km.check(list(inputs), list(outputs))
        except ValueError as e:
            sys.exit(f"tool.py export_torch: {e}")

    def vec(t):
        return [float(v) for v in t]

    return {
        "format": "dropout-mpc-mlp/1",
        "inputs": list(inputs),
        "outputs": list(outputs),
        "activation": activation,
        "dropout": {"p": float(p), "sites": list(sites)},
        "input_scaling": {
            "mean": vec(meta.get("input_mean", [0.0] * n_in)),
            "std": vec(meta.get("input_std", [1.0] * n_in)),
        },
        "output_scaling": {
            "mean": vec(meta.get("output_mean", [0.0] * n_out)),
            "std": vec(meta.get("output_std", [1.0] * n_out)),
        },
        "layers": [{"weight": [vec(row) for row in W], "bias": vec(b)} for _, W, b in layers],
        "training": {"note": "exported from PyTorch by scripts/tool.py export_torch", **meta.get("training", {})},
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model")
    ap.add_argument("out")
    ap.add_argument("--p", type=float)
    ap.add_argument("--sites", help="comma-separated layer indices whose input is dropped out")
    ap.add_argument("--activation", choices=["sigmoid", "tanh", "relu", "softplus"])
    ap.add_argument("--inputs")
    ap.add_argument("--outputs")
    a = ap.parse_args()
    obj = torch.load(a.model, map_location="cpu")
    sites = [int(s) for s in a.sites.split(",") if s] if a.sites is not None else None
    j = export(
        obj,
        a.p,
        sites,
        a.activation,
        a.inputs.split(",") if a.inputs else None,
        a.outputs.split(",") if a.outputs else None,
    )
    with open(a.out, "w") as f:
        json.dump(j, f, indent=1)
        f.write("\n")
    print(f"tool.py export_torch: wrote {a.out} ({len(j['layers'])} layers, dropout sites {j['dropout']['sites']})")


if __name__ == "__main__":
    main()
