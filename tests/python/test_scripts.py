"""pytest: the shell scripts end to end on the built executable (EXE: nothing is rebuilt), each
writing into a temporary OUT, with the figures they report checked against what they ran."""
import os
import re
import subprocess

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXE = os.environ.get("DMPC_EXE", os.path.join(ROOT, "build", "dropout_mpc"))


def script(name, *args, **env):
    r = subprocess.run(["bash", os.path.join(ROOT, "scripts", name), *map(str, args)], cwd=ROOT, capture_output=True,
                       text=True, env={**os.environ, "EXE": EXE, "DMPC_PYTHON": os.environ["PYTHONPATH"],
                                       **{k: str(v) for k, v in env.items()}})
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return r


def test_velocity_state_sh_reports_the_models_held_out_by_session(tmp_path):
    script("velocity_state.sh", OUT=tmp_path)
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("Regenerate with `scripts/velocity_state.sh`")
    assert "first-order lag line" in report and "residual" in report
    # Each held-out session's evaluation was written and the report pools all of them.
    folds = {int(m) for m in re.findall(r"_k(\d+)\.eval\.json", " ".join(os.listdir(tmp_path / "runs")))}
    assert folds == set(range(7))


def test_audit_defaults_sh_finds_the_converged_members_converged(tmp_path):
    script("audit_defaults.sh", OUT=tmp_path, SEEDS="0-0", EVERY=10)
    rows = [line for line in (tmp_path / "report.md").read_text().splitlines() if line.startswith("| p")]
    assert len(rows) == 4  # 2 scenarios x 2 solvers
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[2] == "1"  # one run each
        if cells[1].startswith("box_ddp"):
            assert abs(float(cells[3].split()[0])) < 1e-6  # converged: no gap to the local reference


def test_real_robot_sh_takes_the_warthog_log_to_a_closed_loop(tmp_path):
    r = script("real_robot.sh", "warthog", OUT=tmp_path)
    assert "the model equals data/warthog_mlp.json" in r.stdout  # the shipped model, retrained
    tables = (tmp_path / "tables.md").read_text()
    assert tables.startswith("Regenerate with `scripts/real_robot.sh warthog`")
    sweep = dm.read_sweep(tmp_path / "runs")
    assert len(sweep) == 40  # 2 scenarios x 10 seeds x 2 controllers
    for (sc, ctrl), g in sweep.groupby(["scenario", "controller"]):
        assert f"| {sc} | {ctrl} | {int(g.reached.sum())}/{len(g)} " in tables  # the table counts what ran
    for sc in ("parking", "point_goal"):
        assert (tmp_path / f"{sc}_paths_seed0.png").stat().st_size > 10000


def test_python_step_time_sh_writes_both_parts(tmp_path):
    script("python_step_time.sh", 1, OUT=tmp_path)
    report = (tmp_path / "step_time.md").read_text()
    assert "## Part 1" in report and "## Part 2" in report
    assert re.search(r"median \*\*[0-9.]+ us\*\*", report)


def test_main_sh_runs_both_scenarios_to_the_goal_with_their_figures():
    script("main.sh")
    for sc in ("parking", "point_goal"):
        run = dm.read_run(os.path.join(ROOT, "results", sc))
        assert all(m["reached_goal"] for m in run.metrics.values())
        assert os.path.getsize(os.path.join(ROOT, "results", sc, "paths.png")) > 10000


def test_byte_identity_sh_finds_two_invocations_of_one_executable_identical(tmp_path):
    """Reproducibility: every output of every case (both scenarios, both solvers, every controller,
    obstacles, a delay, a sweep, audits, a calibration, the learning pipeline) twice, the same."""
    r = script("byte_identity.sh", EXE, EXE, tmp_path)
    assert re.search(r"byte_identity: [1-9][0-9]* files compared, 0 differ", r.stdout), r.stdout
