"""pytest: the Python package's bindings (python/dropout_mpc) against the CLI. Run with
PYTHONPATH=build/python, DMPC_EXE=build/dropout_mpc and DMPC_BUILD=build from the repository root
(ctest does)."""
import csv
import json
import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXE = os.environ.get("DMPC_EXE", os.path.join(ROOT, "build", "dropout_mpc"))
BUILD = os.environ.get("DMPC_BUILD", os.path.join(ROOT, "build"))
PARKING = os.path.join(ROOT, "configs", "parking.json")
POINT = os.path.join(ROOT, "configs", "point_goal.json")
OBSTACLE = os.path.join(ROOT, "configs", "obstacles", "blocked_path.json")


def cli(*args, cwd=ROOT):
    return subprocess.run([EXE, *args], check=True, cwd=cwd, capture_output=True, text=True)


def closed_loop(config, overrides, controller):
    """The closed loop of `run`, stepped from Python: trajectory.csv's rows, printed as it prints them."""
    ctrl = dm.Controller.from_config(config, controller=controller, overrides=overrides)
    plant = dm.Plant.from_config(config, overrides=overrides)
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
    subprocess.run(
        [
            EXE,
            "run",
            "--config",
            config,
            "--seed",
            "3",
            "--set",
            f'controllers=["{controller}"]',
            "--out",
            str(tmp_path / "run"),
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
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


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: dm.Controller("no/such.json"), "no/such.json"),
        (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), ["ensemble.M=-1"]), "ensemble.M"),
        (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), ["mpc.horizn=3"]), "mpc.horizn"),
        (
            lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), controller="nope"),
            "not a controller: nope",
        ),
        (
            lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json")).step(np.array([0.0, np.nan, 0.0])),
            "not a finite number",
        ),
        (lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json")).step(np.zeros(2)), "expected 3 numbers"),
        # A state is one-dimensional: a column or a row of a matrix is refused, not flattened (issue 47).
        (
            lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json")).step(np.zeros((3, 1))),
            "Controller.step: x: expected a one-dimensional array or sequence of numbers, got shape (3, 1)",
        ),
        (
            lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json")).step_input(np.zeros((1, 3))),
            "got shape (1, 3)",
        ),
        (
            lambda: dm.Plant(os.path.join(ROOT, "configs", "parking.json")).step(np.zeros((2, 1))),
            "Plant.step: u: expected a one",
        ),
        # Messages name Python's arguments, not the CLI's flags.
        (
            lambda: dm.Controller(os.path.join(ROOT, "configs", "parking.json"), ["ensemble.Mm=3"]),
            "overrides: ensemble.Mm: unknown key",
        ),
        (
            lambda: dm.Plant(os.path.join(ROOT, "configs", "parking.json")).step(np.array([np.inf, 0.0])),
            "not a finite number",
        ),
    ],
)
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


@pytest.mark.parametrize("controller", dm.controller_names())
def test_every_controller_of_the_registry_steps_from_python(controller):
    """Each kind on the obstacle scenario (scenario MPC and cautious Dropout MPC need obstacles):
    a finite input inside the bounds, members where the controller votes, a finite prediction."""
    ctrl = dm.Controller.from_config(OBSTACLE, controller=controller, ensemble__M=4, plant__seed=1)
    x = ctrl.start
    plant = dm.Plant.from_config(OBSTACLE, plant__seed=1)
    for _ in range(3):
        out = ctrl.step(x)
        x = plant.step(out["u"])
    assert np.isfinite(out["u"]).all()
    lo, hi = ctrl.config["mpc"]["u_min"], ctrl.config["mpc"]["u_max"]
    assert (out["u"] >= np.array(lo) - 1e-9).all() and (out["u"] <= np.array(hi) + 1e-9).all()
    votes = controller in ("dropout_mpc", "cautious_dropout_mpc", "mean_vote_mpc")
    assert out["members_u0"].shape == ((4, 2) if votes else (0, 2))
    if votes:  # min-max normalized weights, and u_ens their weighted mean of the members' first inputs
        w = out["members_weight"]
        assert w.max() == 1.0 and w.min() >= 0.0
        assert np.allclose(out["u_ens"], (w[:, None] * out["members_u0"]).sum(0) / w.sum(), rtol=0, atol=1e-12)
    assert np.isfinite(out["mean"]).all() and (out["std"] >= 0).all()
    assert ctrl.steps == 3


def test_a_config_dict_and_keyword_overrides_are_the_file_and_its_set_list():
    with open(POINT) as f:
        doc = json.load(f)
    a = dm.Controller.from_config(doc, plant__seed=4, ensemble__M=3)
    b = dm.Controller(POINT, ["plant.seed=4", "ensemble.M=3"])
    c = dm.Controller.from_config(POINT, overrides={"plant.seed": 4, "ensemble.M": 3})
    x = np.array([0.1, -0.2, 0.3])
    ua, ub, uc = a.step(x)["u"], b.step(x)["u"], c.step(x)["u"]
    assert np.array_equal(ua, ub) and np.array_equal(ub, uc)
    assert a.config == b.config


def test_a_steps_prediction_is_runs_first_uncertainty_row(tmp_path):
    """mean, reported std and the conformal intervals of step 0 are uncertainty.csv's row 0."""
    cli("run", "--config", PARKING, "--seed", "2", "--set", 'controllers=["dropout_mpc"]', "--out", str(tmp_path / "r"))
    with open(tmp_path / "r" / "dropout_mpc" / "uncertainty.csv") as f:
        rows = list(csv.DictReader(f))
    ctrl = dm.Controller.from_config(PARKING, plant__seed=2, ensemble__seed=2)
    out = ctrl.step(ctrl.start)
    assert out["uncertainty_model"] == "calibrated"
    row = rows[0]
    for j, c in enumerate("xy"):
        assert dm.format_number(out["mean"][j]) == row[f"mean_{c}"]
        assert dm.format_number(out["reported_std"][j]) == row[f"std_{c}"]
        assert dm.format_number(out["std"][j]) == row[f"epistemic_std_{c}"]
    assert sorted(out["intervals"]) == [0.68, 0.95]
    for level, (lo, hi) in out["intervals"].items():
        tag = f"{round(level * 100)}"
        for j, c in enumerate(("x", "y", "theta")):
            assert dm.format_number(lo[j]) == row[f"lo_{tag}_{c}"]
            assert dm.format_number(hi[j]) == row[f"hi_{tag}_{c}"]
            assert lo[j] < out["mean"][j] < hi[j]


def test_a_velocity_state_model_predicts_its_velocity_state():
    ctrl = dm.Controller.from_config(
        os.path.join(ROOT, "configs", "warthog_point_goal.json"),
        model__weights=os.path.join(ROOT, "data", "warthog_velocity_mlp.json"),
        ensemble__M=4,
    )
    out = ctrl.step(ctrl.start)
    assert np.isfinite(out["mean_velocity"]).all() and (out["std_velocity"] > 0).all()
    assert np.isfinite(out["u"]).all()


def write_inputs(path, model, rows):
    with open(path, "w") as f:
        f.write(",".join(model.columns) + "\n")
        for r in rows:
            f.write(",".join(dm.format_number(v) for v in r) + "\n")


@pytest.mark.parametrize("weights", ["jackal_mlp.json", "warthog_velocity_mlp.json"])
def test_model_predict_is_the_clis_predict_exactly(tmp_path, weights):
    model = dm.Model.load(os.path.join(ROOT, "data", weights))
    X = np.random.default_rng(0).uniform(-0.5, 0.5, (7, len(model.columns)))
    write_inputs(tmp_path / "in.csv", model, X)
    cli(
        "predict",
        "--weights",
        os.path.join(ROOT, "data", weights),
        "--input",
        str(tmp_path / "in.csv"),
        "--out",
        str(tmp_path / "out.csv"),
        "--samples",
        "9",
        "--seed",
        "5",
    )
    with open(tmp_path / "out.csv") as f:
        got = list(csv.DictReader(f))
    full = model.forward(X)
    mean, std = model.predict(X, samples=9, seed=5)
    assert full.shape == mean.shape == std.shape == (7, len(model.outputs))
    for r in range(7):
        for j, name in enumerate(model.outputs):
            assert dm.format_number(full[r, j]) == got[r][name]
            assert dm.format_number(mean[r, j]) == got[r][f"mean_{name}"]
            assert dm.format_number(std[r, j]) == got[r][f"std_{name}"]
    assert (std > 0).any()


@pytest.mark.parametrize(
    "weights, x", [("jackal_mlp.json", [0.3, -0.2, 0.7]), ("warthog_velocity_mlp.json", [0.3, -0.2, 0.7, 0.4, 0.1])]
)
def test_model_jacobian_matches_central_differences_and_a_wrong_one_is_caught(weights, x):
    model = dm.Model.load(os.path.join(ROOT, "data", weights))
    x, u = np.array(x), np.array([0.6, -0.3])
    f, fx, fu = model.jacobian(x, u)
    assert fx.shape == (len(x), len(x)) and fu.shape == (len(x), 2)
    h = 1e-6
    num_x = np.stack(
        [(model.jacobian(x + h * e, u)[0] - model.jacobian(x - h * e, u)[0]) / (2 * h) for e in np.eye(len(x))], 1
    )
    num_u = np.stack(
        [(model.jacobian(x, u + h * e)[0] - model.jacobian(x, u - h * e)[0]) / (2 * h) for e in np.eye(2)], 1
    )
    scale = max(1.0, np.abs(num_x).max(), np.abs(num_u).max())
    assert np.abs(fx - num_x).max() < 1e-6 * scale and np.abs(fu - num_u).max() < 1e-6 * scale
    wrong = fu.copy()
    wrong[0, 1] += 1e-3  # a derivative off by 1e-3 fails the same check
    assert np.abs(wrong - num_u).max() >= 1e-6 * scale


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda m: m.predict(np.zeros((2, 2)), samples=3), "expected 3 columns (theta,v,omega), got 2"),
        (lambda m: m.predict(np.zeros((2, 3)), samples=0), "samples: expected K >= 1"),
        (lambda m: m.forward(np.array([[0.0, np.nan, 0.0]])), "row 0: not a finite number"),
        (lambda m: m.forward(np.zeros((1, 1, 3))), "3 dimensions"),
        (lambda m: m.jacobian(np.zeros(5), np.zeros(2)), "expected 3 numbers, got 5"),
        (lambda m: dm.Model.load("no/such/weights.json"), "no/such/weights.json"),
        (lambda m: dm.Controller.from_config(PARKING, overrides="ensemble.M=3"), "got a str"),
        (lambda m: dm.Controller.from_config({"ensemble": {"M": "ten"}}), "(config dict): ensemble.M"),
        (lambda m: dm.Controller(PARKING, {"ensemble.M": 3}), "overrides: expected a list of key=value, got a dict"),
        (lambda m: dm.read_run("/no/such/run"), "/no/such/run: does not exist"),
    ],
)
def test_bad_model_and_config_input_raises_one_line(make, message):
    model = dm.Model.load(os.path.join(ROOT, "data", "jackal_mlp.json"))
    with pytest.raises(dm.InputError) as e:
        make(model)
    assert message in str(e.value)
    assert "\n" not in str(e.value)


def test_run_in_process_writes_the_clis_run_directory(tmp_path):
    cli("run", "--config", POINT, "--seed", "1", "--set", "ensemble.M=4", "--out", str(tmp_path / "cli"))
    got = dm.run(POINT, out=tmp_path / "py", plant__seed=1, ensemble__seed=1, ensemble__M=4)
    assert got == str(tmp_path / "py")
    for c in ("neural_mpc", "dropout_mpc"):
        for name in dm.rundir.CONTROLLER_FILES:
            if name.endswith(".csv"):
                assert (tmp_path / "py" / c / name).read_bytes() == (tmp_path / "cli" / c / name).read_bytes(), name
    with pytest.raises(dm.InputError, match="exists") as e:
        dm.run(POINT, out=tmp_path / "py")  # as the CLI: no silent overwrite without force
    assert "use force=True to replace it" in str(e.value) and "--force" not in str(e.value)


def test_the_run_file_table_is_the_librarys_and_judges_by_the_runs_version(tmp_path):
    """rundir's names, columns and required files all come from the C++ table; a run written
    before format versions (no format_version) stays complete, a newer version is refused."""
    table = dm.rundir.RUN_FILES
    assert {r["key"]: r["name"] for r in table} == dm.rundir.FILES
    assert (
        tuple(r["name"] for r in table if r["scope"] == "controller" and r["required_since"] is not None)
        == dm.rundir.CONTROLLER_FILES
    )
    assert {r["name"] for r in table if r["required_since"] is None} == {"horizons.csv", "audit.csv", "audit.json"}
    run = dm.run(POINT, out=tmp_path / "run", scenario__max_time=0.3)
    summary = json.loads((tmp_path / "run" / dm.rundir.SUMMARY).read_text())
    assert summary["format_version"] == dm.rundir.FORMAT_VERSION
    del summary["format_version"]
    (tmp_path / "run" / dm.rundir.SUMMARY).write_text(json.dumps(summary))
    assert dm.rundir.check_complete(run) == (True, "")
    summary["format_version"] = dm.rundir.FORMAT_VERSION + 1
    (tmp_path / "run" / dm.rundir.SUMMARY).write_text(json.dumps(summary))
    ok, why = dm.rundir.check_complete(run)
    assert not ok and why.startswith(f"summary.json's format_version {dm.rundir.FORMAT_VERSION + 1} is newer")


def test_a_nested_dict_override_merges_as_run_plant_does():
    """overrides={"plant": {...}} changes the keys it names and keeps the config's others (issue 47)."""
    wpath = os.path.join(ROOT, "configs", "warthog_parking.json")
    base = dm.Controller.from_config(wpath).config["plant"]
    got = dm.Controller.from_config(wpath, overrides={"plant": {"noise_std": [0.0, 0.0, 0.0]}}).config["plant"]
    assert got["noise_std"] == [0.0, 0.0, 0.0]
    assert got["robot"] == base["robot"] == "warthog" and got["radius"] == base["radius"]
    assert got["slip_omega"] == base["slip_omega"]
    # keyword arguments alike
    kw = dm.Controller.from_config(wpath, plant={"radius": 1.0}).config["plant"]
    assert kw["radius"] == 1.0 and kw["robot"] == "warthog"
    # a wrong key inside the object: one line naming it
    with pytest.raises(dm.InputError, match="overrides: plant.radiuss: unknown key"):
        dm.Controller.from_config(wpath, overrides={"plant": {"radiuss": 1.0}})


def test_ctrl_c_stops_an_in_process_run_and_leaves_no_partial_directory(tmp_path):
    """A run that would take minutes (the goal tolerance cannot be met), interrupted once its
    directory exists: KeyboardInterrupt, within a second, and the directory is gone."""
    out = tmp_path / "run"
    code = (
        f"import dropout_mpc as dm; dm.run({PARKING!r}, out={str(out)!r}, scenario__max_time=600, "
        "scenario__tolerance=1e-9, controllers=['dropout_mpc'])"
    )
    p = subprocess.Popen(["/usr/bin/python3", "-c", code], stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        while not out.exists() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert out.exists() and p.poll() is None, "the run did not start"
        time.sleep(0.5)  # well inside the closed loop
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=30)[1]
        waited = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode != 0 and err.rstrip().endswith("KeyboardInterrupt"), err[-2000:]
    assert waited < 5.0, waited  # the poll is every 50 ms; without it the run goes on for 600 s
    assert not out.exists()


def test_install_puts_an_importable_package_under_the_prefix(tmp_path):
    subprocess.run(["cmake", "--install", BUILD, "--prefix", str(tmp_path)], check=True, capture_output=True)
    site = [d for d, _, files in os.walk(tmp_path) if "__init__.py" in files and d.endswith("dropout_mpc")]
    assert len(site) == 1
    env = {**os.environ, "PYTHONPATH": os.path.dirname(site[0])}
    r = subprocess.run(
        ["/usr/bin/python3", "-c", "import dropout_mpc as dm; print(dm.__file__, len(dm.controller_names()))"],
        check=True,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
    )
    assert r.stdout.startswith(site[0])
    assert (tmp_path / "bin" / "dropout_mpc").exists()
