"""pytest: scripts/tool.py, the package's tools (python/dropout_mpc/tools) and the studies' report
writers (scripts/reports) on real inputs."""
import json
import os
import py_compile
import subprocess

import pytest

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXE = os.environ.get("DMPC_EXE", os.path.join(ROOT, "build", "dropout_mpc"))
TOOLS = os.path.join(ROOT, "python", "dropout_mpc", "tools")
REPORTS = os.path.join(ROOT, "scripts", "reports")


def modules(d):
    return sorted(f[:-3] for f in os.listdir(d) if f.endswith(".py") and f[0] != "_")


def tool(*args, check=True):
    r = subprocess.run(
        ["/usr/bin/python3", os.path.join(ROOT, "scripts", "tool.py"), *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "DMPC_PYTHON": os.environ["PYTHONPATH"]},
    )
    if check:
        assert r.returncode == 0, r.stdout + r.stderr
    return r


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / "r"
    subprocess.run(
        [
            EXE,
            "run",
            "--config",
            os.path.join(ROOT, "configs", "parking.json"),
            "--seed",
            "1",
            "--set",
            "ensemble.M=4",
            "--out",
            str(d),
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    return d


def test_every_tool_compiles_and_is_listed():
    for d in (TOOLS, REPORTS):
        for n in modules(d):
            py_compile.compile(os.path.join(d, n + ".py"), doraise=True)
    assert tool("--list").stdout.split() == sorted(modules(TOOLS) + modules(REPORTS))
    assert not set(modules(TOOLS)) & set(modules(REPORTS))
    r = tool("no_such_tool", check=False)
    assert r.returncode != 0 and r.stderr.strip().startswith("tool.py: no tool 'no_such_tool'")


def test_every_tool_imports_without_running_and_has_a_main():
    import importlib
    import importlib.util

    for n in modules(TOOLS):
        mod = importlib.import_module(f"dropout_mpc.tools.{n}")  # argv is pytest's: a module-level script would fail
        assert callable(getattr(mod, "main", None)), n
    for n in modules(REPORTS):
        spec = importlib.util.spec_from_file_location(f"reports_{n}", os.path.join(REPORTS, n + ".py"))
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        assert callable(getattr(mod, "main", None)), n


def test_the_package_installs_no_study_report_writer():
    """The generic tools only: a study's report writer belongs beside its script."""
    assert modules(TOOLS) == sorted(
        [
            "compare_trees",
            "export_torch",
            "plot_calibration",
            "plot_replay",
            "plot_run",
            "plot_sweep",
            "results_table",
            "train_torch",
        ]
    )


def test_results_table_prints_the_summarys_figures(run_dir):
    out = tool("results_table", run_dir).stdout.splitlines()
    s = dm.rundir.summary(run_dir)
    c = s["controllers"]["dropout_mpc"]
    row = [line for line in out if "| dropout_mpc |" in line]
    assert len(row) == 1
    want = (
        f"| {s['scenario']} | dropout_mpc | {'yes' if c['reached_goal'] else 'no'} | {c['time_to_goal']:.2f} "
        f"| {c['final_error']['position']:.4f} |"
    )
    assert row[0].startswith(want)
    assert tool("results_table", run_dir.parent / "none", check=False).stderr.strip().endswith("does not exist")


def test_plot_run_draws_the_figures(run_dir):
    tool("plot_run", run_dir)
    for f in ("paths.png",):
        assert (run_dir / f).stat().st_size > 10000


def test_compare_trees_ignores_timing_and_catches_any_other_byte(tmp_path):
    for who, t, x in (("a", 3, "0.5"), ("b", 4, "0.5")):
        d = tmp_path / who / "run"
        d.mkdir(parents=True)
        (d / "metrics.json").write_text(
            json.dumps({"b": 1, "step_time_ms": {"median": t}, "c": [{"real_time_factor": t}]})
        )
        (d / "summary.csv").write_text(f"scenario,neural_mpc_step_median_ms,neural_mpc_reached\np,{t},1\n")
        (d / "trajectory.csv").write_text(f"step,x\n0,{x}\n")
        (d / "run.stdout").write_text(f"took {t} s")
    r = tool("compare_trees", tmp_path / "a", tmp_path / "b")
    assert r.stdout.strip().endswith("4 files compared, 0 differ (" + str(tmp_path) + ")")
    (tmp_path / "b" / "run" / "trajectory.csv").write_text("step,x\n0,0.50000000000000011\n")
    (tmp_path / "b" / "run" / "extra.csv").write_text("")
    r = tool("compare_trees", tmp_path / "a", tmp_path / "b", check=False)
    assert r.returncode == 1
    assert r.stdout.splitlines()[:2] == ["differs: run/trajectory.csv", "only in new: run/extra.csv"]


def test_sessions_before_keeps_the_earlier_sessions_row_for_row(tmp_path):
    src = tmp_path / "d.csv"
    src.write_text("x,session\n0.5,0\n0.25,2\n1e-3,1\n7,3\n")
    tool("sessions_before", src, tmp_path / "inner.csv", 2)
    assert (tmp_path / "inner.csv").read_text() == "x,session\n0.5,0\n1e-3,1\n"


def test_robot_configs_give_configs_the_controller_takes(tmp_path):
    (tmp_path / "plant.json").write_text(json.dumps({"plant": {"slip_v": 0.9, "slip_omega": 0.8}}))
    os.symlink(os.path.join(ROOT, "data", "warthog_mlp.json"), tmp_path / "mlp.json")
    tool("robot_configs", tmp_path, "husky")
    for sc in ("parking", "point_goal"):
        cfg = json.load(open(tmp_path / f"{sc}.json"))
        assert cfg["plant"]["robot"] == "husky" and cfg["plant"]["radius"] == 0.534 and cfg["plant"]["slip_v"] == 0.9
        ctrl = dm.Controller.from_config(tmp_path / f"{sc}.json", ensemble__M=2)
        assert ctrl.config["scenario"]["name"] == f"husky_{sc}"


def test_plot_sweep_draws_a_sweep_without_its_summary_csv(tmp_path):
    sweep = tmp_path / "s"
    subprocess.run(
        [
            EXE,
            "sweep",
            "--base",
            os.path.join(ROOT, "configs", "point_goal.json"),
            "--grid",
            "ensemble.M=2,3",
            "--grid",
            "ensemble.lambda=0.5,0.7",
            "--seeds",
            "0-1",
            "--set",
            "scenario.max_time=2",
            "--out",
            str(sweep),
            "--jobs",
            "2",
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    os.remove(sweep / "summary.csv")
    tool("plot_sweep", sweep)
    pngs = [f for f in os.listdir(sweep) if f.endswith(".png")]
    assert pngs and all((sweep / f).stat().st_size > 5000 for f in pngs)
    r = tool("plot_sweep", tmp_path / "none", check=False)
    assert r.returncode != 0 and r.stderr.strip() == f"tool.py plot_sweep: {tmp_path / 'none'}: not a sweep directory"
