"""pytest: read_run and read_sweep on real run and sweep directories written by the CLI."""
import csv
import os
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

import dropout_mpc as dm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXE = os.environ.get("DMPC_EXE", os.path.join(ROOT, "build", "dropout_mpc"))
POINT = os.path.join(ROOT, "configs", "point_goal.json")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / "r"
    subprocess.run(
        [EXE, "run", "--config", POINT, "--seed", "0", "--set", "ensemble.M=4", "--out", str(d)],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    return d


def test_read_run_gives_every_file_as_exact_numbers(run_dir):
    r = dm.read_run(run_dir)
    assert set(r.controllers) == {"neural_mpc", "dropout_mpc"}
    for c in r.controllers:
        with open(run_dir / c / "trajectory.csv") as f:
            rows = list(csv.DictReader(f))
        t = r.trajectory[r.trajectory.controller == c]
        assert len(t) == len(rows)
        assert [dm.format_number(v) for v in t.x] == [row["x"] for row in rows]  # the same doubles
        assert r.metrics[c]["reached_goal"] is True
    assert list(r.trajectory.columns) == ["controller", *dm.rundir.COLUMNS["trajectory.csv"]]
    assert r.members[r.members.controller == "dropout_mpc"].member.nunique() == 4
    assert len(r.members[r.members.controller == "neural_mpc"]) == 0
    assert r.horizons is None  # not kept without output.horizons
    u = r.uncertainty
    assert list(u.columns[1 : len(dm.rundir.COLUMNS["uncertainty.csv"]) + 1]) == dm.rundir.COLUMNS["uncertainty.csv"]
    assert "lo_95_x" in u.columns and (u.hi_95_x >= u.lo_95_x).all()


@pytest.mark.parametrize(
    "remove, reason",
    [("summary.json", "no summary.json"), ("dropout_mpc/metrics.json", "stands without dropout_mpc/metrics.json")],
)
def test_an_incomplete_run_is_refused_with_the_librarys_reason(run_dir, tmp_path, remove, reason):
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    os.remove(copy / remove)
    assert dm.rundir.check_complete(copy) == (False, reason if "/" not in remove else f"summary.json {reason}")
    with pytest.raises(dm.InputError, match="not a complete run directory"):
        dm.read_run(copy)


def test_a_changed_header_is_refused_naming_the_file(run_dir, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    p = copy / "neural_mpc" / "inputs.csv"
    p.write_text(p.read_text().replace("v_nn", "v_net", 1))
    with pytest.raises(dm.InputError, match="inputs.csv: expected the columns"):
        dm.read_run(copy)


def test_read_sweep_is_summarize_s_table_without_writing(tmp_path):
    sweep = tmp_path / "sweep"
    subprocess.run(
        [
            EXE,
            "sweep",
            "--base",
            POINT,
            "--grid",
            "ensemble.M=2,3",
            "--seeds",
            "0-1",
            "--out",
            str(sweep),
            "--jobs",
            "2",
            "--set",
            "scenario.max_time=1.5",
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    os.remove(sweep / "summary.csv")
    wide = dm.read_sweep(sweep, wide=True)
    assert not (sweep / "summary.csv").exists()  # reading writes nothing
    subprocess.run([EXE, "summarize", str(sweep)], check=True, cwd=ROOT, capture_output=True)
    want = pd.read_csv(sweep / "summary.csv", float_precision="round_trip")
    assert list(wide.columns) == list(want.columns)
    pd.testing.assert_frame_equal(wide.reset_index(drop=True), want, check_dtype=False)
    long = dm.read_sweep(sweep)
    assert len(long) == 2 * len(wide) and set(long.controller) == {"neural_mpc", "dropout_mpc"}
    assert sorted(long["ensemble.M"].unique()) == [2, 3]
    d = long[long.controller == "dropout_mpc"].set_index("job").time_to_goal
    assert np.array_equal(
        d.values, wide.set_index("job").loc[d.index, "dropout_mpc_time_to_goal"].values, equal_nan=True
    )
    with open(sweep / "summary.csv", newline="") as f:
        assert dm.rundir.sweep_rows(sweep) == list(csv.DictReader(f))  # the text, field for field
    with pytest.raises(dm.InputError, match="not a sweep directory"):
        dm.read_sweep(tmp_path / "none")
