"""pytest: the Python package (python/dropout_mpc) against the CLI. Run with PYTHONPATH=build/python
and DMPC_EXE=build/dropout_mpc from the repository root (ctest does)."""
import math
import os
import subprocess

import numpy as np
import pytest

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXE = os.environ.get("DMPC_EXE", os.path.join(ROOT, "build", "dropout_mpc"))


def closed_loop(config, overrides, controller):
    """The closed loop of `run`, stepped from Python: trajectory.csv's rows, printed as it prints them."""
    ctrl = dm.Controller(config, overrides, controller=controller)
    plant = dm.Plant(config, overrides)
    max_steps = math.floor(ctrl.max_time / ctrl.period + 1e-9)
    rows = ["step,t,x,y,theta"]
    x, step = plant.state, 0
    while True:
        t = step * ctrl.period
        rows.append(",".join(dm.format_number(v) for v in (float(step), t, *x)))
        if dm.pose_distance(x, ctrl.goal) <= ctrl.tolerance or step >= max_steps:
            break
        out = ctrl.step(x)
        x = plant.step(out["u"])
        step += 1
        if plant.collided:
            break
    return "\n".join(rows) + "\n"


@pytest.mark.parametrize("controller", ["neural_mpc", "dropout_mpc"])
def test_stepping_from_python_gives_runs_trajectory_byte_for_byte(tmp_path, controller):
    config = os.path.join(ROOT, "configs", "point_goal.json")
    subprocess.run([EXE, "run", "--config", config, "--seed", "3", "--set", f'controllers=["{controller}"]', "--out",
                    str(tmp_path / "run")], check=True, cwd=ROOT, capture_output=True)
    want = (tmp_path / "run" / controller / "trajectory.csv").read_text()
    got = closed_loop(config, ["plant.seed=3", "ensemble.seed=3"], controller)
    assert got == want
    assert want.count("\n") > 10  # a real run, not an empty one


def test_a_step_reports_the_members_and_the_prediction():
    ctrl = dm.Controller(os.path.join(ROOT, "configs", "parking.json"), ["ensemble.M=5"])
    out = ctrl.step(np.zeros(3))
    assert out["members_u0"].shape == (5, 2)
    assert (out["members_weight"] >= 0).all() and out["members_weight"].max() > 0
    assert (out["std"] > 0).all()
    assert out["nn_status"] in ("ok", "max_iter", "max_eval")
    assert np.isnan(out["mean_velocity"]).all()  # a kinematic model has no velocity state
    ctrl.reset()
    assert ctrl.steps == 0
    again = ctrl.step(np.zeros(3))
    assert np.array_equal(again["u"], out["u"])  # reset: the same first step


@pytest.mark.parametrize("make, message", [
    (lambda: dm.Controller("no/such.json"), "no/such.json"),
    (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), ["ensemble.M=-1"]), "ensemble.M"),
    (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), ["mpc.horizn=3"]), "mpc.horizn"),
    (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), controller="nope"), "not a controller: nope"),
    (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json")).step(np.array([0.0, np.nan, 0.0])),
     "not a finite number"),
    (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json")).step(np.zeros(2)), "expected 3 numbers"),
    (lambda: dm.Plant(os.path.join(ROOT, "configs", "parking.json")).step(np.array([np.inf, 0.0])),
     "not a finite number"),
])
def test_bad_input_raises_the_librarys_one_line_message(make, message):
    with pytest.raises(dm.InputError) as e:
        make()
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_two_controllers_step_in_two_threads_as_they_do_alone():
    from concurrent.futures import ThreadPoolExecutor
    config = os.path.join(ROOT, "configs", "parking.json")

    def run(seed):
        c = dm.Controller(config, [f"ensemble.seed={seed}", "ensemble.threads=1"])
        x = np.zeros(3)
        return [c.step(x)["u"] for _ in range(3)]

    alone = [run(1), run(2)]
    with ThreadPoolExecutor(2) as pool:
        together = list(pool.map(run, [1, 2]))
    for a, b in zip(alone, together):
        assert all(np.array_equal(p, q) for p, q in zip(a, b))
