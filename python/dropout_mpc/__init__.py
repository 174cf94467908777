"""dropout_mpc in Python: the C++ library's controllers, plant and network, stepped by the caller,
and the run and sweep directories as pandas DataFrames.

    import dropout_mpc as dm
    ctrl = dm.Controller.from_config("configs/point_goal.json", controller="dropout_mpc", plant__seed=0)
    plant = dm.Plant.from_config("configs/point_goal.json", plant__seed=0)
    out = ctrl.step(plant.state)        # out["u"], out["mean"], out["std"], out["members_u0"], ...
    plant.step(out["u"])

    model = dm.Model.load("data/jackal_mlp.json")
    mean, std = model.predict(X, samples=50, seed=0)     # X: (N, len(model.columns))

    run = dm.read_run(dm.run("configs/parking.json", out="results/py_run"))
    run.trajectory, run.uncertainty, run.metrics["dropout_mpc"]

A config is a path or a dict (a config document); overrides are `run --set`'s: a list of
"key=value", a dict {"dotted.key": value}, or keyword arguments with "__" for the dots
(plant__seed=3). Bad input raises dropout_mpc.InputError (a ValueError) with the library's
one-line message. From the build tree: PYTHONPATH=build/python; installed: docs/python.md.
"""
from . import _core, rundir, stats  # noqa: F401
from ._core import (
    Controller,
    InputError,
    Model,
    Plant,
    controller_names,
    fit_unicycle_slip,  # noqa: F401
    format_number,
    pose_distance,
)
from .rundir import Run, read_run, read_sweep  # noqa: F401


def _overrides(overrides, kw):
    """run --set's list of "key=value" from a list, a dict {"dotted.key": value} and keyword
    arguments with "__" for the dots (in that order); values as JSON."""
    import json

    if isinstance(overrides, str):
        raise InputError("overrides: expected a list of key=value or a dict, got a str")
    if isinstance(overrides, dict):
        out = [f"{k}={json.dumps(v)}" for k, v in overrides.items()]
    else:
        out = list(overrides or [])
    return out + [f"{k.replace('__', '.')}={json.dumps(v)}" for k, v in kw.items()]


def _controller_from_config(cls, config, controller="dropout_mpc", overrides=None, **kw):
    """A controller of the registry (controller_names()) on a config path or dict."""
    return cls(config, _overrides(overrides, kw), controller)


def _plant_from_config(cls, config, overrides=None, **kw):
    """The config's simulated plant, on `run`'s noise stream."""
    return cls(config, _overrides(overrides, kw))


def _model_load(cls, path):
    """A weights file (dropout-mpc-mlp/1)."""
    import os

    return cls(os.fspath(path))


Controller.from_config = classmethod(_controller_from_config)
Plant.from_config = classmethod(_plant_from_config)
Model.load = classmethod(_model_load)


def run(config, out=None, overrides=None, force=False, **kw):
    """`dropout_mpc run` in-process (the GIL released): the config's controllers in closed loop,
    the run directory written as the CLI writes it. Returns the run directory's path."""
    return _core.run(config, _overrides(overrides, kw), out, force)


__all__ = [
    "Controller",
    "InputError",
    "Model",
    "Plant",
    "Run",
    "controller_names",
    "fit_unicycle_slip",
    "format_number",
    "pose_distance",
    "read_run",
    "read_sweep",
    "run",
    "rundir",
    "stats",
]
