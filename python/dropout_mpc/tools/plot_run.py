"""Draws the paper's figures of one run directory from its CSVs alone.

    /usr/bin/python3 scripts/tool.py plot_run RUN_DIR

Writes into RUN_DIR: paths.png (every controller's path with its outcome, start, goal, heading
arrows, the goal's tolerance and the robot's footprint at the start and the goal to scale, an X
at the end of each run that missed; with obstacles, the obstacles, the footprint along each path
and each first contact), inputs.png (applied v and omega, with Dropout MPC's u_nn and u_ens parts,
and the input bounds the solves obeyed), uncertainty.png (std of the predicted next state),
states.png (x, y and the wrapped heading against time; a velocity-state run adds v_b and
omega_b) and, when the run wrote horizons.csv (output.horizons), horizons.png (the members'
predicted horizons, the paper's Fig. 3). Legends sit beside the axes.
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

from .. import rundir  # noqa: E402  (after matplotlib.use) the run directory's names and rule, the library's

ALL_CONTROLLERS = [
    ("neural_mpc", "Neural MPC", "tab:blue"),
    ("dropout_mpc", "Dropout MPC", "tab:red"),
    ("oracle_mpc", "Oracle MPC", "tab:gray"),
    ("cautious_dropout_mpc", "Cautious Dropout MPC", "tab:green"),
    ("scenario_mpc", "Scenario MPC", "tab:purple"),
    ("mean_vote_mpc", "Mean-vote MPC", "tab:orange"),
]


def ran(data):
    """The (name, label, colour) of the controllers the run ran, in the figures' order."""
    return [c for c in ALL_CONTROLLERS if c[0] in data]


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


def wrap(a):
    """Angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2 * np.pi)


def broken(t, a):
    """A wrapped angle with NaN where it jumps by more than pi, so that no line crosses the plot."""
    t, a = np.asarray(t, dtype=float), np.asarray(a, dtype=float)
    jump = np.flatnonzero(np.abs(np.diff(a)) > np.pi)
    return np.insert(t, jump + 1, np.nan), np.insert(a, jump + 1, np.nan)


def legend_outside(ax, **kw):
    """The legend to the right of the axes, off the data."""
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def outcome(m):
    """A controller's outcome in a few words, from its metrics.json."""
    if m.get("reached_goal"):
        return f"reached in {m['time_to_goal']:.2f} s"
    if m.get("collided"):
        return f"MISSED: contact at {m['contact_time']:.2f} s"
    e = m["final_error"]
    return f"MISSED: final error {e['position']:.3f} m, {e['heading']:.2f} rad"


def draw_paths(run_dir, cfg, data, metrics):
    """paths.png: paths with heading arrows, the goal's tolerance and the robot's footprint at the
    start and the goal, to scale; obstacles, footprints along the paths and each first contact; the
    end of every run that missed the goal."""
    start, goal, tol = cfg["scenario"]["start"], cfg["scenario"]["goal"], cfg["scenario"]["tolerance"]
    missed = [label for name, label, _ in ran(data) if not metrics[name].get("reached_goal")]
    fig, ax = plt.subplots(figsize=(8.5, 6), layout="constrained")
    obstacles = cfg["scenario"].get("obstacles", [])
    radius = cfg["plant"].get("radius", 0.0)
    for o in obstacles:
        ax.add_patch(plt.Circle(o["center"], o["radius"], color="0.35", alpha=0.6, lw=0))
    if radius > 0:
        for pose, what in ((start, "start"), (goal, "goal")):
            ax.add_patch(
                plt.Circle(
                    pose[:2],
                    radius,
                    fill=False,
                    color="k",
                    ls=":",
                    lw=1.0,
                    label=f"footprint at the start and goal (radius {radius:g} m)" if what == "start" else None,
                )
            )
    ax.add_patch(
        plt.Circle(
            goal[:2], tol, fill=True, color="gold", alpha=0.5, lw=0, label=f"goal tolerance ({tol:g}, position part)"
        )
    )
    # Fewer footprints and arrows per path as controllers are added, so that five stay readable.
    crowd = len(ran(data))
    for name, label, color in ran(data):
        tr = data[name]["trajectory"]
        m = metrics[name]
        ax.plot(tr["x"], tr["y"], color=color, label=f"{label}: {outcome(m)}")
        if obstacles:
            for i in range(0, len(tr["x"]), max(1, len(tr["x"]) // (8 if crowd <= 2 else 3))):
                ax.add_patch(plt.Circle((tr["x"][i], tr["y"][i]), radius, fill=False, color=color, alpha=0.35, lw=0.8))
            if m.get("collided"):
                ax.add_patch(plt.Circle((tr["x"][-1], tr["y"][-1]), radius, fill=False, color=color, lw=1.5, ls="--"))
        if not m.get("reached_goal"):
            ax.plot(tr["x"][-1], tr["y"][-1], "X", color=color, markersize=11, mec="k", mew=0.8)
        every = max(1, len(tr["x"]) // (12 if crowd <= 2 else 5))
        ax.quiver(
            tr["x"][::every],
            tr["y"][::every],
            np.cos(tr["theta"][::every]),
            np.sin(tr["theta"][::every]),
            color=color,
            scale=25,
            width=0.004,
            alpha=0.8,
        )
    arrow = max(0.15, 0.5 * radius)
    for pose, label, marker in ((start, "start", "o"), (goal, "goal", "*")):
        ax.plot(pose[0], pose[1], marker, color="k", markersize=10, label=label)
        ax.arrow(
            pose[0],
            pose[1],
            arrow * np.cos(pose[2]),
            arrow * np.sin(pose[2]),
            color="k",
            width=0.01 * max(1.0, arrow / 0.4),
            length_includes_head=True,
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    title = f"{cfg['scenario']['name']}: paths"
    if missed:
        title += "\nmissed the goal (X): " + ", ".join(missed)
    ax.set_title(title, fontsize=10)
    fig.savefig(os.path.join(run_dir, "paths.png"), dpi=120)
    plt.close(fig)


def draw_inputs(run_dir, cfg, summary, data):
    """inputs.png: the applied inputs, Dropout MPC's parts, and the bounds every solve obeyed
    (mpc.u_min/u_max after model_range)."""
    bounds = summary.get("input_bounds") or {
        "v": [cfg["mpc"]["u_min"][0], cfg["mpc"]["u_max"][0]],
        "omega": [cfg["mpc"]["u_min"][1], cfg["mpc"]["u_max"][1]],
        "source": cfg["mpc"].get("input_bounds", "config"),
    }
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True, layout="constrained")
    for i, (key, unit) in enumerate((("v", "v [m/s]"), ("omega", "omega [rad/s]"))):
        for name, label, color in ran(data):
            u = data[name]["inputs"]
            if not u:
                continue
            axes[i].step(u["t"], u[key], where="post", color=color, label=f"{label}: applied u")
            if name == "dropout_mpc":
                axes[i].step(
                    u["t"],
                    u[key + "_nn"],
                    where="post",
                    color="k",
                    ls=":",
                    alpha=0.7,
                    label=f"{label}: u_nn (full network)",
                )
                axes[i].step(
                    u["t"],
                    u[key + "_ens"],
                    where="post",
                    color="tab:olive",
                    ls="--",
                    alpha=0.8,
                    label=f"{label}: u_ens (members' vote)",
                )
        for j, b in enumerate(bounds[key]):
            axes[i].axhline(
                b, color="0.3", lw=1.0, ls="-.", label=f"input bounds ({bounds['source']})" if j == 0 else None
            )
        axes[i].set_ylabel(unit)
        axes[i].grid(True, alpha=0.3)
        legend_outside(axes[i])
    axes[1].set_xlabel("t [s]")
    fig.suptitle(f"{cfg['scenario']['name']}: command inputs")
    fig.savefig(os.path.join(run_dir, "inputs.png"), dpi=120)
    plt.close(fig)


def per_state_figure(path, title, rows, draw, ylabel):
    """One figure, one row per (state, unit) of rows, each drawn by draw(ax, key)."""
    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 2.3 * len(rows) + 0.8), sharex=True, layout="constrained")
    for i, (key, unit) in enumerate(rows):
        draw(axes[i], key)
        axes[i].set_ylabel(ylabel(key, unit))
        axes[i].grid(True, alpha=0.3)
        if i == 0 or key == "v_b":  # the velocity rows have lines of their own
            legend_outside(axes[i])
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def draw_std(ax, key, data, model):
    """The reported std of the next state's `key` (and the members' spread beside it)."""
    for name, label, color in ran(data):
        u = data[name]["uncertainty"]
        if not u:
            continue
        if key in ("v_b", "omega_b"):  # the velocity state: the members' spread only
            ax.plot(u["t"], u["epistemic_std_" + key], color=color, label=f"{label}: members' spread")
            continue
        ax.plot(u["t"], u["std_" + key], color=color, label=f"{label}: reported std")
        if model != "epistemic":
            ax.plot(
                u["t"],
                u["epistemic_std_" + key],
                color=color,
                ls="--",
                alpha=0.6,
                label=f"{label}: members' spread",
            )


def body_rates(tr, period):
    """The body-frame forward and heading rates over each control period, from the poses."""
    dx, dy, dth = np.diff(tr["x"]), np.diff(tr["y"]), wrap(np.diff(tr["theta"]))
    th = tr["theta"][:-1]
    return tr["t"][1:], (np.cos(th) * dx + np.sin(th) * dy) / period, dth / period


def draw_state(ax, key, data, goal, period):
    """The trajectories' `key` (the heading wrapped), with the goal's line."""
    for name, label, color in ran(data):
        tr = data[name]["trajectory"]
        if key == "theta":
            ax.plot(*broken(tr["t"], wrap(tr["theta"])), color=color, label=label)
        elif key in ("v_b", "omega_b"):
            t, v, w = body_rates(tr, period)
            ax.plot(t, v if key == "v_b" else w, color=color, label=label)
            u = data[name]["uncertainty"]
            if u and "mean_" + key in u:
                ax.plot(
                    u["t"] + period,
                    u["mean_" + key],
                    color=color,
                    ls=":",
                    alpha=0.7,
                    label=f"{label}: members' predicted mean",
                )
        else:
            ax.plot(tr["t"], tr[key], color=color, label=label)
    target = {"x": goal[0], "y": goal[1], "theta": wrap(goal[2])}.get(key)
    if target is not None:
        ax.axhline(target, color="k", ls="--", lw=0.8, label="goal")
    if key == "theta":
        ax.set_ylim(-np.pi * 1.05, np.pi * 1.05)


def draw_per_state(run_dir, cfg, summary, data):
    """uncertainty.png and states.png: the std of the predicted next state and the state
    trajectories, one row per state (a velocity-state run adds v_b and omega_b)."""
    goal, period = cfg["scenario"]["goal"], cfg["control"]["period"]
    velocity = any("mean_v_b" in data[n]["uncertainty"] for n, _, _ in ran(data))
    model = summary.get("uncertainty_model", "epistemic")
    what = {
        "epistemic": "the spread of the M MC-dropout members' next states",
        "predictive": "the members' spread with the fitted residual added",
        "calibrated": "the members' spread with the residual, times the fitted scale",
    }.get(model, model)
    rows = list(STATES) + ([("v_b", "m/s"), ("omega_b", "rad/s")] if velocity else [])
    per_state_figure(
        os.path.join(run_dir, "uncertainty.png"),
        f"std of the next state (M = {cfg['ensemble']['M']})\nuncertainty.model = {model}: {what}",
        rows,
        lambda ax, key: draw_std(ax, key, data, model),
        lambda key, unit: f"std {key} [{unit}]",
    )
    per_state_figure(
        os.path.join(run_dir, "states.png"),
        "state trajectories (heading wrapped to (-pi, pi]"
        + ("; v_b, omega_b: the body rates over each control period" if velocity else "")
        + ")",
        rows,
        lambda ax, key: draw_state(ax, key, data, goal, period),
        lambda key, unit: f"{key} [{unit}]",
    )


def draw_horizons(run_dir, cfg, data):
    """horizons.png: the members' predicted horizons (paper Fig. 3), when the run kept them."""
    goal = cfg["scenario"]["goal"]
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
                ax.plot(
                    hz["x"][m],
                    hz["y"][m],
                    color="k" if nn else "tab:gray",
                    lw=1.5 if nn else 0.8,
                    alpha=1.0 if nn else 0.6,
                )
        ax.plot(goal[0], goal[1], "*", color="k", markersize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"predicted horizons at steps {steps} (black: full network)")
        fig.tight_layout()
        fig.savefig(os.path.join(run_dir, "horizons.png"), dpi=120)
        plt.close(fig)


def main(run_dir):
    rundir.require_complete(run_dir, "tool.py plot_run")
    cfg = rundir.config(run_dir)
    summary = rundir.summary(run_dir)
    data, metrics = {}, {}
    for name, _, _ in [c for c in ALL_CONTROLLERS if c[0] in cfg["controllers"]]:
        d = os.path.join(run_dir, name)
        data[name] = {
            k.split(".")[0]: read_csv(os.path.join(d, k))
            for k in (rundir.TRAJECTORY, rundir.INPUTS, rundir.UNCERTAINTY)
        }
        metrics[name] = rundir.metrics(run_dir, name)
        hz = os.path.join(d, rundir.HORIZONS)
        if os.path.exists(hz):
            data[name]["horizons"] = read_csv(hz)

    draw_paths(run_dir, cfg, data, metrics)
    draw_inputs(run_dir, cfg, summary, data)
    draw_per_state(run_dir, cfg, summary, data)
    draw_horizons(run_dir, cfg, data)
    print(f"tool.py plot_run: figures written to {run_dir}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: tool.py plot_run RUN_DIR")
    main(sys.argv[1])
