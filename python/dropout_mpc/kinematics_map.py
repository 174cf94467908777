#!/usr/bin/python3
"""The kinematics map of include/dropout_mpc/model/kinematics_map.hpp, for the Python scripts.

A weights file's names decide it:
  inputs   features of z = (x, y, theta, v, omega[, v_b, omega_b]): x, y, v, omega (raw), theta
           (wrapped to (-pi, pi], older files), sin_theta, cos_theta, and the body velocity state
           v_b, omega_b (a dataset's prev_xdot_body, prev_thetadot: a velocity-state model);
  outputs  world frame (xdot, ydot, thetadot), or body frame (xdot_body, ydot_body, thetadot),
           whose world-frame rates are the first two rotated by theta.
Works on numpy arrays or torch tensors (anything with the math of its module), row-wise.
The interop test (tests/torch/test_torch_interop.py) checks it against `dropout_mpc predict`.
"""
import math

FEATURES = ["x", "y", "theta", "v", "omega", "sin_theta", "cos_theta", "v_b", "omega_b"]
WORLD = ["xdot", "ydot", "thetadot"]
BODY = ["xdot_body", "ydot_body", "thetadot"]
Z = ["x", "y", "theta", "v", "omega"]
# z's columns 5 and 6 for a velocity-state model: the dataset's previous rates (`dataset --previous-rates`).
VELOCITY = ["prev_xdot_body", "prev_thetadot"]


def has_velocity(inputs):
    """Whether the features read the body velocity state (z then has 7 columns)."""
    return "v_b" in inputs or "omega_b" in inputs


def check(inputs, outputs):
    """Raises ValueError unless (inputs, outputs) name a kinematics model; returns its frame."""
    bad = [n for n in inputs if n not in FEATURES]
    if bad:
        raise ValueError(f"inputs: {bad[0]!r} is not one of the controller's features {FEATURES}")
    for need in ("v", "omega"):
        if need not in inputs:
            raise ValueError(f"inputs: the controller needs {need!r} among the inputs, got {inputs}")
    if list(outputs) == WORLD:
        return "world"
    if list(outputs) == BODY:
        return "body"
    raise ValueError(f"outputs: the controller needs {WORLD} (world frame) or {BODY} (body frame), got {outputs}")


def _wrap(lib, a):
    """(-pi, pi], as util/angles.hpp's wrap_angle: angles already there are returned unchanged."""
    w = (a + math.pi) % (2 * math.pi) - math.pi  # [-pi, pi)
    w = lib.where(w <= -math.pi, w + 2 * math.pi, w)
    return lib.where((a > -math.pi) & (a <= math.pi), a, w)


def features(lib, z, inputs):
    """The network input of rows z (n x 5: x, y, theta, v, omega; n x 7 with v_b, omega_b) for the named features."""
    cols = []
    for n in inputs:
        if n in ("x", "y", "v", "omega"):
            cols.append(z[:, Z.index(n)])
        elif n == "theta":
            cols.append(_wrap(lib, z[:, 2]))
        elif n == "sin_theta":
            cols.append(lib.sin(z[:, 2]))
        elif n == "cos_theta":
            cols.append(lib.cos(z[:, 2]))
        elif n in ("v_b", "omega_b"):
            cols.append(z[:, 5 if n == "v_b" else 6])
        else:
            raise ValueError(f"unknown feature {n!r}")
    return lib.stack(cols, 1)


def to_network(lib, rates, theta, frame):
    """Targets of a network for world-frame rates (n x 3) at headings theta: R(theta)' r in the body frame."""
    if frame == "world":
        return rates
    c, s = lib.cos(theta), lib.sin(theta)
    return lib.stack([c * rates[:, 0] + s * rates[:, 1], -s * rates[:, 0] + c * rates[:, 1], rates[:, 2]], 1)


def to_world(lib, g, theta, frame):
    """World-frame rates from a network's outputs g (n x 3) at headings theta: R(theta) g."""
    if frame == "world":
        return g
    c, s = lib.cos(theta), lib.sin(theta)
    return lib.stack([c * g[:, 0] - s * g[:, 1], s * g[:, 0] + c * g[:, 1], g[:, 2]], 1)
