"""pytest: the shell scripts end to end on the built executable (EXE: nothing is rebuilt), each
writing into a temporary OUT, with the figures they report checked against what they ran."""
import json
import os
import re
import subprocess

import pytest

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXE = os.environ.get("DMPC_EXE", os.path.join(ROOT, "build", "dropout_mpc"))


def script(name, *args, **env):
    r = subprocess.run(
        ["bash", os.path.join(ROOT, "scripts", name), *map(str, args)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "EXE": EXE, "DMPC_PYTHON": os.environ["PYTHONPATH"], **{k: str(v) for k, v in env.items()}},
    )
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


def test_convergence_sh_counts_the_solves_it_ran(tmp_path):
    script(
        "convergence.sh", OUT=tmp_path, SEEDS="0-0", STEP_SEEDS="0-1", CONFIGS="point_goal warthog_point_goal", EVERY=10
    )
    report = (tmp_path / "report.md").read_text()
    assert "Regenerate with `scripts/convergence.sh`" in report
    rows = {
        tuple(c.strip() for c in line.strip("|").split("|")[:3]): line
        for line in report.splitlines()
        if line.startswith("| point_goal") or line.startswith("| warthog") or line.startswith("| own_robot")
    }
    # Every run it made is in the table, with the shares solves.csv gives.
    for config, model in (
        ("point_goal", "shipped"),
        ("warthog_point_goal", "shipped"),
        ("warthog_point_goal", "tanh"),
        ("warthog_point_goal", "relu"),
        ("own_robot", "shipped"),
    ):
        for c in ("neural_mpc", "dropout_mpc"):
            name = config if model == "shipped" else f"{config}@{model}"
            st = [r["status"] for r in dm.rundir.csv_rows(tmp_path / "runs" / name / "seed=0", c, "solves.csv")]
            share = st.count("ok") / len(st)
            assert f"| {share:.4f} (" in rows[(config, model, c)], (config, model, c)
    assert "| point_goal | shipped | dropout_mpc | box_ddp | 1/1 | 1.0000" in report  # the Jackal: all converged
    # The step target from its own runs, over STEP_SEEDS (two here), paired by seed.
    assert (tmp_path / "step_runs" / "warthog_point_goal@tanh" / "seed=1").is_dir()
    assert any(line.startswith("| shipped | 2 | ") for line in report.splitlines())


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


# The studies and the other report scripts, each at its smallest (the knobs their headers name: OUT,
# SEEDS, GOAL_SET, MODELS, EPOCHS, ...): every command of the script runs, the report comes out, and
# its counts are those of the runs it made. Nothing shipped or committed is written.
SMOKE_GOALS = os.path.join(ROOT, "tests", "python", "data", "goal_set_smoke.json")
SHIPPED = ["data/jackal_mlp.json", "data/zoo", "results"]


def tree_digest(paths):
    """path -> (size, mtime) of every file under the given repository paths (what a quick look must
    not touch; results/ may hold a study's gigabyte of runs, so no contents)."""
    out = {}
    for p in paths:
        full = os.path.join(ROOT, p)
        files = [full] if os.path.isfile(full) else [os.path.join(d, f) for d, _, fs in os.walk(full) for f in fs]
        for f in files:
            st = os.stat(f)
            out[os.path.relpath(f, ROOT)] = (st.st_size, st.st_mtime_ns)
    return out


@pytest.fixture
def untouched():
    """Fails the test if it changed a shipped model or anything under results/."""
    before = tree_digest(SHIPPED)
    yield
    after = tree_digest(SHIPPED)
    assert sorted(after) == sorted(before), set(after) ^ set(before)
    assert [k for k in before if before[k] != after[k]] == []


def reached(sweep, **where):
    """'k/n' of the sweep's rows matching where (column = value)."""
    g = sweep
    for k, v in where.items():
        g = g[g[k] == v]
    assert len(g) > 0, where
    return f"{int(g.reached.sum())}/{len(g)}"


def test_study_overfit_sh_tables_count_the_runs_it_made(tmp_path, untouched):
    script(
        "study_overfit.sh",
        OUT=tmp_path,
        SEEDS="0-0",
        GOAL_SET=SMOKE_GOALS,
        MODELS="data/jackal_mlp.json,data/zoo/paper.json",
    )
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("# Does the ensemble help?")
    sweep = dm.read_sweep(tmp_path / "runs" / "lambda_0.7")
    assert len(sweep) == 2 * 2 * 2  # models x goals x controllers
    for name, weights in (("shipped", "data/jackal_mlp.json"), ("paper", "data/zoo/paper.json")):
        n = reached(sweep, **{"model.weights": weights, "controller": "neural_mpc"})
        d = reached(sweep, **{"model.weights": weights, "controller": "dropout_mpc"})
        assert re.search(rf"^\| {name} \| {n} = [^|]* \| {d} = ", report, re.M), name
    for f in ("summary.csv", "success.png", "paired.png", "per_goal.png"):
        assert (tmp_path / f).stat().st_size > 0


def test_study_obstacles_sh_tables_count_the_runs_it_made(tmp_path, untouched):
    script(
        "study_obstacles.sh",
        OUT=tmp_path,
        SEEDS="0-0",
        OBSTACLES="configs/obstacles/close_pass.json",
        MODELS="data/jackal_mlp.json",
        SCALING_M="2",
        SCALING_SEEDS="0-0",
    )
    report = (tmp_path / "report.md").read_text()
    sweep = dm.read_sweep(tmp_path / "runs" / "zoo")
    assert len(sweep) == 4  # one scenario, one model, one seed, four controllers
    for ctrl in ("neural_mpc", "dropout_mpc", "cautious_dropout_mpc", "scenario_mpc"):
        assert f"| shipped | {ctrl} | {reached(sweep, controller=ctrl)} = " in report
    oracle = dm.read_sweep(tmp_path / "runs" / "oracle")
    assert f"| oracle_mpc | {reached(oracle, controller='oracle_mpc')} = " in report
    assert (tmp_path / "outcomes.png").stat().st_size > 10000


def test_study_lag_sh_then_calibration_lag_sh(tmp_path, untouched):
    script("study_lag.sh", OUT=tmp_path, SEEDS="0-0", GOAL_SET=SMOKE_GOALS, EPOCHS=2)
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("Regenerate with `scripts/study_lag.sh`")
    for tau in ("0.35", "1.0"):
        models = tmp_path / "runs" / f"tau_{tau}" / "models"
        for m in ("kinematic", "velocity", "velocity_scarce"):
            assert json.loads((models / f"{m}.json").read_text())["training"]["config"]["epochs"] == 2
        oracle = dm.read_sweep(tmp_path / "runs" / f"tau_{tau}" / "oracle")
        assert len(oracle) == 2 and set(oracle.controller) == {"oracle_mpc"}
    script("calibration_lag.sh", OUT=tmp_path, SEEDS="0-0", CAL_SEEDS="100-100")
    cal = (tmp_path / "calibration.md").read_text()
    assert cal.startswith("Regenerate with `scripts/calibration_lag.sh`")
    assert f"({tmp_path}/runs/tau_1.0/models/velocity.json)" in cal and "point_goal x seeds 0-0" in cal
    assert re.search(r"^\| both \| Dropout MPC \| calibrated \| \d+ \|", cal, re.M)


def test_calibration_study_sh_calibrates_a_copy_of_the_shipped_model(tmp_path, untouched):
    script("calibration_study.sh", OUT=tmp_path, SEEDS="0-0", CAL_SEEDS="100-100", FRESH_SEEDS="105-105")
    w = json.loads((tmp_path / "jackal_mlp.json").read_text())
    assert w["calibration"]["scale_fit"]["runs"] == 10  # 10 calibration goals x seed 100
    tables = (tmp_path / "tables.md").read_text()
    for model in ("epistemic", "predictive", "calibrated"):
        assert re.search(rf"^\| both \| Dropout MPC \| {model} \|", tables, re.M)
        assert (tmp_path / f"reliability_{model}.png").stat().st_size > 10000
    assert "fresh seeds (105-105)" in tables


def test_zoo_sh_trains_and_calibrates_every_model_elsewhere(tmp_path, untouched):
    script("zoo.sh", OUT=tmp_path, EPOCHS=2, CAL_SEEDS="100-100")
    names = ["paper", "scarce_01", "scarce_05", "scarce_20", "forward_only", "overtrained", "unbiased", "raw_theta"]
    for n in names:
        w = json.loads((tmp_path / "zoo" / f"{n}.json").read_text())
        assert w["training"]["config"]["epochs"] == 2 and "calibration" in w, n
    # A subsampled model's residual is fitted on every row it did not train on.
    w = json.loads((tmp_path / "zoo" / "scarce_01.json").read_text())
    assert w["calibration"]["residual_fit"]["rows"] == w["training"]["rows_in_file"] - w["training"]["n_train"]
    rows = [
        line.split("|")[1].strip()
        for line in (tmp_path / "report.md").read_text().splitlines()
        if line.startswith("| ")
    ][1:]
    assert rows == ["jackal_mlp.json"] + [n + ".json" for n in names]  # the shipped model, then the zoo


def test_heading_inputs_sh(tmp_path, untouched):
    script("heading_inputs.sh", OUT=tmp_path, EPOCHS=2, GOAL_SET=SMOKE_GOALS, SEEDS="0-0", TARGET_SEEDS="0-0")
    report = (tmp_path / "report.md").read_text()
    for m in ("raw_theta", "sincos", "body"):
        assert json.loads((tmp_path / "models" / f"{m}.json").read_text())["training"]["config"]["epochs"] == 2
    targets = dm.read_sweep(tmp_path / "targets")
    assert len(targets) == 2 * 3  # goals x controllers
    assert "## In closed loop" in report


def test_warthog_sessions_sh(tmp_path, untouched):
    script("warthog_sessions.sh", OUT=tmp_path, SEEDS="0", EPOCHS=2)
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("Regenerate with `scripts/warthog_sessions.sh`")
    evals = [f for f in os.listdir(tmp_path / "runs") if f.endswith(".eval.json")]
    # Seed 0: 7 outer folds x 4 recipes, 6 inner folds x 2 recipes, 7 in-sample fits.
    assert len(evals) == 7 * 4 + 6 * 2 + 7


def test_robot_lag_sh_warthog(tmp_path, untouched):
    script("robot_lag.sh", "warthog", OUT=tmp_path, SEEDS="0-0")
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("Regenerate with `scripts/robot_lag.sh warthog`")
    for cd in ("0", json.loads((tmp_path / "runs" / "plant.json").read_text())["plant"]["delay"]):
        sweep = dm.read_sweep(tmp_path / "runs" / f"control_delay_{cd}")
        assert len(sweep) == 2 * 2 * 2  # scenarios x models x controllers


def test_smoothness_study_sh(tmp_path, untouched):
    script("smoothness_study.sh", OUT=tmp_path, SEEDS="0-0", JSEEDS="0-0", GOAL_SET=SMOKE_GOALS)
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("Regenerate with `scripts/smoothness_study.sh`")
    for s in ("warthog_before", "warthog_range_only", "warthog_shipped", "jackal_before", "jackal_after"):
        assert len(dm.read_sweep(tmp_path / "runs" / s)) == 4, s  # 2 scenarios x 2 controllers


def test_layout_step_time_sh_pairs_every_seed(tmp_path, untouched):
    script("layout_step_time.sh", 1, OUT=tmp_path, SEEDS="0-1", EPOCHS=2)
    report = (tmp_path / "step_time.md").read_text()
    rows = [line for line in report.splitlines() if re.match(r"^\| 1 \| \d \|", line)]
    assert [r.split("|")[2].strip() for r in rows] == ["0", "1"]
    assert "over the 2 paired runs" in report


def test_solver_comparison_sh(tmp_path, untouched):
    script("solver_comparison.sh", OUT=tmp_path, SEEDS="0-0", EVERY=20)
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("Regenerate with `scripts/solver_comparison.sh`")
    for name, words in (
        ("slsqp_budget15", "SLSQP, budget 15"),
        ("slsqp_converged", "SLSQP converged"),
        ("box_ddp", "box_ddp converged (unblocked), own"),
        ("box_ddp_feedback", "box_ddp converged, feedback"),
    ):
        sweep = dm.read_sweep(tmp_path / name)
        assert len(sweep) == 2 * 2, name  # scenarios x controllers
        for sc in ("parking", "point_goal"):
            d = reached(sweep, scenario=sc, controller="dropout_mpc")
            assert re.search(rf"^\| {sc} \| {re.escape(words)}[^|]* \| {d} \|", report, re.M), (name, sc)
    # The M x lambda rows: M 1, 2, 5, 10, 20 at lambda 0.7 and lambda 0.5-1.0 at M = 10, per scenario.
    assert len(re.findall(r"^\| (parking|point_goal) \| \d+ \| [0-9.]+ \| \d+/\d+ \|", report, re.M)) == 2 * 10


def test_step_time_ab_sh_writes_its_report(tmp_path):
    script("step_time_ab.sh", EXE, EXE, 1, OUT=tmp_path / "runs", SEEDS="0-0", REPORT=tmp_path / "report.md")
    report = (tmp_path / "report.md").read_text()
    assert "Every seed 0-0 and scenario" in report and "round 1 of 1:" in report
    runs = os.listdir(tmp_path / "runs")
    assert len(runs) == 2 * (1 + 2 * 2)  # scenarios x (budgeted SLSQP on one, two settings on both)


@pytest.mark.parametrize("reps", [1, 2])
def test_bench_sh_prints_a_row_per_benchmark(tmp_path, reps):
    bench = os.path.join(os.path.dirname(EXE), "dropout_mpc_bench")
    script(
        "bench.sh",
        "--benchmark_filter=BM_NetworkForwardJacobian|BM_RolloutAdjoint",
        "--benchmark_min_time=0.01",
        BENCH=bench,
        REPS=reps,
        OUT=tmp_path,
    )
    rows = [line for line in (tmp_path / "bench.md").read_text().splitlines() if line.startswith("| BM_")]
    assert [r.split("|")[1].strip() for r in rows] == ["BM_NetworkForwardJacobian", "BM_RolloutAdjoint/20"]
    assert all(float(r.split("|")[2]) > 0 for r in rows)


def test_every_script_answers_help_passes_shellcheck_and_is_run_by_a_test():
    scripts = sorted(
        n for n in os.listdir(os.path.join(ROOT, "scripts")) if os.path.isfile(os.path.join(ROOT, "scripts", n))
    )
    named = ""
    for d, _, fs in os.walk(os.path.join(ROOT, "tests")):
        named += "".join(
            open(os.path.join(d, f), errors="replace").read() for f in fs if f.endswith((".py", ".sh", ".cpp"))
        )
    named += open(os.path.join(ROOT, "scripts", "test.sh")).read()
    # Sourced or started by a script a test runs: stamp.sh and study_common.sh by the studies,
    # slurm_array.sh by slurm_sweep.sh (each array task of the Slurm stage's sweeps).
    inner = {"stamp.sh": "study_overfit.sh", "study_common.sh": "study_overfit.sh", "slurm_array.sh": "slurm_sweep.sh"}
    for name in scripts:
        if name in inner:
            assert f"/{name}" in open(os.path.join(ROOT, "scripts", inner[name])).read(), name
            continue
        if name.endswith(".sh"):
            r = subprocess.run(["bash", os.path.join(ROOT, "scripts", name), "--help"], capture_output=True, text=True)
            assert r.returncode == 0 and r.stdout.strip() and "Regenerate" not in r.stdout, name
        # A test (or scripts/test.sh) runs it: its name in a test file is where that test is.
        assert re.search(rf"[\"/ ]{re.escape(name)}([\" ]|$)", named, re.M), f"scripts/{name}: no test runs it"
    shell = [os.path.join("scripts", n) for n in scripts if n.endswith(".sh")]
    shell += [
        os.path.join("tests", "slurm", n)
        for n in sorted(os.listdir(os.path.join(ROOT, "tests", "slurm")))
        if n.endswith(".sh")
    ] + ["fuzz/run.sh", ".ci/run"]
    r = subprocess.run(["shellcheck", "-x", *shell], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:]


def test_sources_follow_the_style_and_a_file_that_does_not_is_named(tmp_path):
    """scripts/lint.sh: clang-format-14, black and flake8 on the repository; and on files that break
    each rule (the negative control), every one named."""
    lint = os.path.join(ROOT, "scripts", "lint.sh")
    r = subprocess.run(["bash", lint], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
    assert re.search(r"lint: \d+ C\+\+ and \d+ Python files follow the style", r.stdout)
    bad_cpp, bad_py, good_py = tmp_path / "bad.cpp", tmp_path / "bad.py", tmp_path / "good.py"
    bad_cpp.write_text("int  f( int x ){return x;}\n")
    bad_py.write_text("import os,sys\nx=1\n")
    good_py.write_text("x = 1\n")
    r = subprocess.run(["bash", lint, str(bad_cpp), str(bad_py)], capture_output=True, text=True)
    assert r.returncode == 1
    assert f"not clang-formatted: {bad_cpp}" in r.stdout and f"not black-formatted: {bad_py}" in r.stdout
    assert f"{bad_py}:1:10: E401" in r.stdout and "F401 'os' imported but unused" in r.stdout
    assert subprocess.run(["bash", lint, str(good_py)], capture_output=True).returncode == 0
    long_py = tmp_path / "long.py"
    long_py.write_text("def f():\n    global x\n" + "    x = 1\n" * 80)
    r = subprocess.run(["bash", lint, str(long_py)], capture_output=True, text=True)
    assert r.returncode == 1 and f"{long_py}:1: f is 82 lines (at most 80)" in r.stdout
    assert f"{long_py}:2: global x" in r.stdout


def test_plant_identification_sh_reports_every_fit_it_made(tmp_path):
    script("plant_identification.sh", OUT=tmp_path, LENGTHS="30", PIECES=2, ORACLE_SEEDS="0-0")
    report = (tmp_path / "report.md").read_text()
    assert "Regenerate with `scripts/plant_identification.sh`" in report
    fits = sorted(p.name[:-4] for p in (tmp_path / "fits").glob("*.txt"))
    assert "whole_warthog" in fits and "piece_0030s_1" in fits and "session_6" in fits
    for name in fits:  # each fit has its row: its intervals, or the refusal it printed
        assert f"| {name} |" in report, name
    whole = json.loads((tmp_path / "fits" / "whole_warthog.json").read_text())
    assert whole["written"]["form"] in ("slip", "lag")
    assert f"| whole_warthog | {whole['rows']} / {whole['segments']} |" in report
    assert (tmp_path / "replay_warthog.png").stat().st_size > 10000  # the replays drawn
    # The oracle's cells count the runs it made on each written plant.
    for name in fits:
        runs = list((tmp_path / "oracle" / name).glob("*/seed=0/summary.json"))
        if (tmp_path / "fits" / f"{name}.plant.json").exists():
            assert len(runs) == 2, name
            ok = [json.loads(p.read_text())["controllers"]["oracle_mpc"]["reached_goal"] for p in sorted(runs)]
            assert f"| {int(ok[0])}/1, {int(ok[1])}/1 |" in report, name
    # fit-plant's lag beside evaluate's lag line: a row per log and channel, the line's rows counted.
    for robot in ("warthog", "husky"):
        ev = json.loads((tmp_path / "lag" / f"{robot}.ev.json").read_text())
        for ch in ("v", "omega"):
            assert f"| {robot} | {ch} | " in report and f"({ev['lag_line']['n_fit']} rows) |" in report


def test_warthog_models_sh_reads_what_it_ran(tmp_path):
    script("warthog_models.sh", OUT=tmp_path, SEEDS="0-0")
    report = (tmp_path / "report.md").read_text()
    assert report.startswith("# Which model and plant the shipped Warthog configs run")
    rows = dm.read_sweep(tmp_path / "runs" / "closed_loop")
    assert len(rows) == 2 * 2 * 2  # scenarios x models x controllers
    assert report.count("| 1/1 [") + report.count("| 0/1 [") == 8
    shipped = json.load(open(os.path.join(ROOT, "configs", "warthog_parking.json")))["model"]["weights"]
    assert f"`model.weights` = {shipped}," in report
