"""Dropout MPC in front of a plant the tool does not know: a closed loop in plain Python.

The plant is the user's own: a unicycle whose speed and turn rate follow the command through a
first-order lag, with a gain error and a yaw-rate bias, integrated at 100 Hz, plus a round
obstacle on the way. The controller is the package's Dropout MPC on the shipped Jackal network,
told about the obstacle through its config (a dict). The plot shows the path and the predicted
next-state uncertainty at every step.

    PYTHONPATH=build/python /usr/bin/python3 examples/own_plant.py [--out results/examples/own_plant.png]
"""
import argparse
import math
import os

import numpy as np

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OBSTACLE = {"center": [1.25, -0.05], "radius": 0.3}
CONFIG = {
    "model": {"weights": os.path.join(ROOT, "data", "jackal_mlp.json")},
    "scenario": {
        "name": "own_plant",
        "start": [0.0, 0.0, 0.0],
        "goal": [2.5, 0.0, 0.0],
        "tolerance": 0.08,
        "max_time": 25.0,
        "obstacles": [OBSTACLE],
    },
    "ensemble": {"M": 10, "lambda": 0.7},
}


class LaggedBiasedUnicycle:
    """The user's robot: body speed and turn rate relax towards gain * command with time constant
    tau; the turn rate carries a constant bias. State (x, y, theta, v, omega)."""

    def __init__(self, x0, tau=(0.15, 0.2), gain=(0.9, 0.95), omega_bias=0.05, radius=0.25, dt=0.01, seed=0):
        self.s = np.array([*x0, 0.0, 0.0], float)
        self.tau, self.gain, self.bias, self.radius, self.dt = np.array(tau), np.array(gain), omega_bias, radius, dt
        self.rng = np.random.default_rng(seed)

    def advance(self, u, period):
        for _ in range(round(period / self.dt)):
            x, y, th, v, w = self.s
            target = self.gain * np.asarray(u) + np.array([0.0, self.bias])
            dv, dw = (target - np.array([v, w])) / self.tau
            self.s += self.dt * np.array([v * math.cos(th), v * math.sin(th), w, dv, dw])
            self.s[:2] += self.rng.normal(0.0, 0.002, 2) * math.sqrt(self.dt)  # a little slip
        return self.pose

    @property
    def pose(self):
        return self.s[:3].copy()

    def clearance(self, obstacle):
        return float(np.hypot(*(self.s[:2] - obstacle["center"])) - obstacle["radius"] - self.radius)


def closed_loop(config=CONFIG, seed=0):
    """Steps the controller on the user's plant until the goal, the time limit or a contact."""
    ctrl = dm.Controller.from_config(config, controller="dropout_mpc", ensemble__seed=seed)
    plant = LaggedBiasedUnicycle(ctrl.start, seed=seed)
    log = {"t": [], "pose": [], "u": [], "std": [], "clearance": []}
    x, reached = plant.pose, False
    for k in range(math.floor(ctrl.max_time / ctrl.period + 1e-9) + 1):
        log["t"].append(k * ctrl.period)
        log["pose"].append(x)
        log["clearance"].append(plant.clearance(OBSTACLE))
        if dm.pose_distance(x, ctrl.goal) <= ctrl.tolerance:
            reached = True
            break
        if log["clearance"][-1] < 0:
            break  # contact: a failure
        out = ctrl.step(x)
        log["u"].append(out["u"])
        log["std"].append(out["reported_std"])
        x = plant.advance(out["u"], ctrl.period)
    log = {k: np.array(v) for k, v in log.items()}
    log["reached"] = reached
    log["goal"] = ctrl.goal
    return log


def plot(log, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    p = log["pose"]
    a.plot(p[:, 0], p[:, 1], "-", label="path")
    a.add_patch(plt.Circle(OBSTACLE["center"], OBSTACLE["radius"], color="0.6", label="obstacle"))
    a.plot(*log["goal"][:2], "k*", ms=12, label="goal")
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.legend(loc="upper left")
    a.set_title("reached" if log["reached"] else "not reached")
    t = log["t"][: len(log["std"])]
    for j, name in enumerate(("x [m]", "y [m]", "theta [rad]")):
        b.plot(t, log["std"][:, j], label=f"std {name}")
    b.set_xlabel("t [s]")
    b.set_ylabel("predicted next-state std")
    b.legend()
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "examples", "own_plant.png"))
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    log = closed_loop(seed=a.seed)
    plot(log, a.out)
    t = log["t"][-1]
    print(
        f"own_plant: {'reached the goal' if log['reached'] else 'did not reach the goal'} at t = {t:.1f} s, "
        f"smallest clearance {log['clearance'].min():.3f} m; plot: {a.out}"
    )
    raise SystemExit(0 if log["reached"] else 1)


if __name__ == "__main__":
    main()
