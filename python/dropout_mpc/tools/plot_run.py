"""Draws the paper's figures of one run directory from its CSVs alone.

    /usr/bin/python3 scripts/tool.py plot_run RUN_DIR

Writes into RUN_DIR: paths.png (every controller's path, start, goal, heading arrows; with
obstacles, the obstacles, the robot's footprint along each path and each first contact),
inputs.png (applied v and omega, with Dropout MPC's u_nn and u_ens parts), uncertainty.png
(std of the predicted next state), states.png (x, y, theta against time) and, when the run wrote
horizons.csv (output.horizons), horizons.png (the members' predicted horizons, the paper's Fig. 3).
"""
import sys

if __name__ == "__main__" and any(a in ("-h", "--help") for a in sys.argv[1:]):
    print(__doc__.strip())
    sys.exit(0)
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import rundir  # the run directory's names and completeness rule, the library's

ALL_CONTROLLERS = [("neural_mpc", "Neural MPC", "tab:blue"), ("dropout_mpc", "Dropout MPC", "tab:red"),
                   ("oracle_mpc", "Oracle MPC", "tab:gray"), ("cautious_dropout_mpc", "Cautious Dropout MPC", "tab:green"),
                   ("scenario_mpc", "Scenario MPC", "tab:purple"), ("mean_vote_mpc", "Mean-vote MPC", "tab:orange")]
CONTROLLERS = ALL_CONTROLLERS  # the run's, set in main()
STATES = (("x", "m"), ("y", "m"), ("theta", "rad"))


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        col = [r[key] for r in rows]
        try:
            out[key] = np.array([float(v) for v in col])
        except ValueError:
            out[key] = np.array(col)
    return out


def main(run_dir):
    global CONTROLLERS
    rundir.require_complete(run_dir, "tool.py plot_run")
    cfg = rundir.config(run_dir)
    summary = rundir.summary(run_dir)
    CONTROLLERS = [c for c in ALL_CONTROLLERS if c[0] in cfg["controllers"]]
    start = cfg["scenario"]["start"]
    goal = cfg["scenario"]["goal"]
    data = {}
    for name, _, _ in CONTROLLERS:
        d = os.path.join(run_dir, name)
        data[name] = {k.split(".")[0]: read_csv(os.path.join(d, k))
                      for k in (rundir.TRAJECTORY, rundir.INPUTS, rundir.UNCERTAINTY)}
        hz = os.path.join(d, rundir.HORIZONS)
        if os.path.exists(hz):
            data[name]["horizons"] = read_csv(hz)

    # Paths with heading arrows; obstacles, footprints and contacts.
    fig, ax = plt.subplots(figsize=(6, 6))
    obstacles = cfg["scenario"].get("obstacles", [])
    radius = cfg["plant"].get("radius", 0.0)
    for o in obstacles:
        ax.add_patch(plt.Circle(o["center"], o["radius"], color="0.35", alpha=0.6, lw=0))
    # Fewer footprints and arrows per path as controllers are added, so that five stay readable.
    crowd = len(CONTROLLERS)
    for name, label, color in CONTROLLERS:
        tr = data[name]["trajectory"]
        ax.plot(tr["x"], tr["y"], color=color, label=label)
        if obstacles:
            m = rundir.metrics(run_dir, name)
            for i in range(0, len(tr["x"]), max(1, len(tr["x"]) // (8 if crowd <= 2 else 3))):
                ax.add_patch(plt.Circle((tr["x"][i], tr["y"][i]), radius, fill=False, color=color, alpha=0.35, lw=0.8))
            if m.get("collided"):
                ax.add_patch(plt.Circle((tr["x"][-1], tr["y"][-1]), radius, fill=False, color=color, lw=1.5, ls="--"))
                ax.plot(tr["x"][-1], tr["y"][-1], "x", color=color, markersize=10, mew=2,
                        label=f"{label}: contact at {m['contact_time']:.2f} s")
        every = max(1, len(tr["x"]) // (12 if crowd <= 2 else 5))
        ax.quiver(tr["x"][::every], tr["y"][::every], np.cos(tr["theta"][::every]), np.sin(tr["theta"][::every]),
                  color=color, scale=25, width=0.004, alpha=0.8)
    for pose, label, marker in ((start, "start", "o"), (goal, "goal", "*")):
        ax.plot(pose[0], pose[1], marker, color="k", markersize=10, label=label)
        ax.arrow(pose[0], pose[1], 0.15 * np.cos(pose[2]), 0.15 * np.sin(pose[2]), color="k", width=0.01)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if crowd <= 2:
        ax.legend()
    else:  # beside the axes, not over the paths
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title(f"{cfg['scenario']['name']}: paths")
    fig.tight_layout()
    fig.savefig(os.path.join(run_dir, "paths.png"), dpi=120)
    plt.close(fig)

    # Inputs.
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for i, (key, unit) in enumerate((("v", "v [m/s]"), ("omega", "omega [rad/s]"))):
        for name, label, color in CONTROLLERS:
            u = data[name]["inputs"]
            if not u:
                continue
            axes[i].step(u["t"], u[key], where="post", color=color, label=label)
            if name == "dropout_mpc":
                axes[i].step(u["t"], u[key + "_nn"], where="post", color=color, ls=":", alpha=0.7, label="u_nn")
                axes[i].step(u["t"], u[key + "_ens"], where="post", color="tab:green", ls="--", alpha=0.7, label="u_ens")
        axes[i].set_ylabel(unit)
        axes[i].grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[1].set_xlabel("t [s]")
    fig.suptitle("command inputs")
    fig.tight_layout()
    fig.savefig(os.path.join(run_dir, "inputs.png"), dpi=120)
    plt.close(fig)

    # Uncertainty of the predicted next state, and the state trajectories: one row per state.
    def per_state(filename, title, draw, ylabel):
        fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for i, (key, unit) in enumerate(STATES):
            draw(axes[i], i, key)
            axes[i].set_ylabel(ylabel(key, unit))
            axes[i].grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        axes[2].set_xlabel("t [s]")
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(os.path.join(run_dir, filename), dpi=120)
        plt.close(fig)

    def draw_std(ax, i, key):
        for name, label, color in CONTROLLERS:
            u = data[name]["uncertainty"]
            if u:
                ax.plot(u["t"], u["std_" + key], color=color, label=f"{label}: reported std")
                if model != "epistemic":
                    ax.plot(u["t"], u["epistemic_std_" + key], color=color, ls="--", alpha=0.6,
                            label=f"{label}: members' spread")

    def draw_state(ax, i, key):
        for name, label, color in CONTROLLERS:
            tr = data[name]["trajectory"]
            ax.plot(tr["t"], tr[key], color=color, label=label)
        ax.axhline(goal[i], color="k", ls="--", lw=0.8, label="goal")

    model = summary.get("uncertainty_model", "epistemic")
    what = {"epistemic": "the spread of the M MC-dropout members' next states",
            "predictive": "the members' spread with the fitted residual added",
            "calibrated": "the members' spread with the residual, times the fitted scale"}.get(model, model)
    per_state("uncertainty.png", f"std of the next state, uncertainty.model = {model}: {what} "
              f"(M = {cfg['ensemble']['M']})", draw_std, lambda key, unit: f"std {key} [{unit}]")
    per_state("states.png", "state trajectories", draw_state, lambda key, unit: f"{key} [{unit}]")

    # Members' predicted horizons (paper Fig. 3).
    hz = data["dropout_mpc"].get("horizons") if "dropout_mpc" in data else None
    if hz:
        steps = sorted(set(int(s) for s in hz["step"]))
        fig, ax = plt.subplots(figsize=(6, 6))
        tr = data["dropout_mpc"]["trajectory"]
        ax.plot(tr["x"], tr["y"], color="tab:red", lw=2, label="Dropout MPC path")
        for s in steps:
            sel = hz["step"] == s
            for member in sorted(set(hz["member"][sel])):
                m = sel & (hz["member"] == member)
                nn = member == "nn"
                ax.plot(hz["x"][m], hz["y"][m], color="k" if nn else "tab:gray", lw=1.5 if nn else 0.8,
                        alpha=1.0 if nn else 0.6)
        ax.plot(goal[0], goal[1], "*", color="k", markersize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"predicted horizons at steps {steps} (black: full network)")
        fig.tight_layout()
        fig.savefig(os.path.join(run_dir, "horizons.png"), dpi=120)
        plt.close(fig)
    print(f"tool.py plot_run: figures written to {run_dir}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: tool.py plot_run RUN_DIR")
    main(sys.argv[1])
