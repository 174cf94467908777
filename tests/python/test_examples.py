"""pytest: the examples run and do what they say."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "examples"))

import own_plant  # noqa: E402


def test_dropout_mpc_brings_the_users_own_lagged_biased_plant_past_the_obstacle_to_the_goal():
    log = own_plant.closed_loop(seed=0)
    assert log["reached"]
    assert log["clearance"].min() > 0  # never touched the obstacle
    assert log["t"][-1] < 15.0
    # the plant is not the model: the lag and the bias are felt (the path bends away from a straight line)
    assert abs(log["pose"][:, 1]).max() > 0.3


def test_the_example_script_plots_and_exits_zero(tmp_path):
    out = tmp_path / "own_plant.png"
    r = subprocess.run(
        ["/usr/bin/python3", os.path.join(ROOT, "examples", "own_plant.py"), "--out", str(out)],
        capture_output=True,
        text=True,
        env=os.environ,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "reached the goal" in r.stdout
    assert out.stat().st_size > 10000
