"""dropout_mpc in Python: the C++ library's controllers and plant, stepped by the caller.

    import dropout_mpc as dm
    ctrl = dm.Controller("configs/point_goal.json", ["plant.seed=0"], controller="dropout_mpc")
    plant = dm.Plant("configs/point_goal.json", ["plant.seed=0"])
    out = ctrl.step(plant.state)        # out["u"], out["mean"], out["std"], out["members_u0"], ...
    plant.step(out["u"])

From the build tree: PYTHONPATH=build/python (the build writes the package there).
Bad input raises dropout_mpc.InputError (a ValueError) with the library's one-line message.
"""
from ._core import Controller, InputError, Plant, controller_names, format_number, pose_distance  # noqa: F401

__all__ = ["Controller", "InputError", "Plant", "controller_names", "format_number", "pose_distance"]
