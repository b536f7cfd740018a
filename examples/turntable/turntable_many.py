"""Optional: the turntable's state map at many states at once (what a user may add for speed).

The equation check (``crossval equations turntable``) calls ``to_mujoco``, ``map_jacobian`` and
``map_drift`` of turntable_system.py about five times per state; these are the same three
over arrays of states (``t`` (N,), ``X`` (N, 9), ``U`` (N, 1)), with numpy in place of the
per-state calls.  Nothing else uses them, and the check compares each with its one-state form
at every 20th state (the "state map" record): a mistake here fails under its own name.
"""
from __future__ import annotations

import numpy as np


def _rotations(quat: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotation matrices (body to world) of unit quaternions (N, 4), w first."""
    w, x, y, z = quat.T
    return np.stack([np.stack([w * w + x * x - y * y - z * z, 2 * (x * y - w * z),
                               2 * (x * z + w * y)], axis=-1),
                     np.stack([2 * (x * y + w * z), w * w - x * x + y * y - z * z,
                               2 * (y * z - w * x)], axis=-1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x),
                               w * w - x * x - y * y + z * z], axis=-1)], axis=1)


def _spin(X, omega, r):
    """(N, 3) world angular velocity: the rolling constraint's omega_x = (Omega x - v_y)/r,
    omega_y = (v_x + Omega y)/r (turntable_model.py), and omega_z."""
    return np.column_stack([(omega * X[:, 0] - X[:, 7]) / r, (X[:, 6] + omega * X[:, 1]) / r,
                            X[:, 8]])


def _addresses(model):
    ball, hinge = model.joint("ball_free"), model.joint("table_hinge")
    return int(ball.qposadr[0]), int(ball.dofadr[0]), int(hinge.qposadr[0]), int(hinge.dofadr[0])


def to_mujoco_many(penetration, model, t, X, U, p):
    """``to_mujoco`` at every row: the fields it writes, as arrays."""
    qa, va, qh, vh = _addresses(model)
    n, omega = len(X), U[:, 0]
    quat = X[:, 2:6] / np.linalg.norm(X[:, 2:6], axis=1, keepdims=True)
    qpos = np.tile(model.qpos0, (n, 1))
    qpos[:, qh] = omega * t
    qpos[:, qa], qpos[:, qa + 1], qpos[:, qa + 2] = X[:, 0], X[:, 1], p[1] - penetration(model)
    qpos[:, qa + 3:qa + 7] = quat
    qvel = np.zeros((n, model.nv))
    qvel[:, vh] = omega
    qvel[:, va], qvel[:, va + 1] = X[:, 6], X[:, 7]
    qvel[:, va + 3:va + 6] = np.einsum("nji,nj->ni", _rotations(quat), _spin(X, omega, p[1]))
    ctrl = np.zeros((n, model.nu))
    ctrl[:, model.actuator("table_motor").id] = omega
    return {"qpos": qpos, "qvel": qvel, "ctrl": ctrl}


def map_jacobian_many(model, t, X, U, p):
    """``map_jacobian`` at every row (N, nv, 3)."""
    _, va, _, _ = _addresses(model)
    R = _rotations(X[:, 2:6] / np.linalg.norm(X[:, 2:6], axis=1, keepdims=True))
    r = p[1]
    J = np.zeros((len(X), model.nv, 3))
    J[:, va, 0] = J[:, va + 1, 1] = 1.0
    J[:, va + 3:va + 6] = np.swapaxes(R, 1, 2) @ np.array([[0.0, -1.0 / r, 0.0],
                                                           [1.0 / r, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return J


def map_drift_many(model, t, X, U, p, Xdot, Udot):
    """``map_drift`` at every row (N, nv): the hinge's rate Udot, and R^T (dw/dt + w x w_R)."""
    _, va, _, vh = _addresses(model)
    norm = np.linalg.norm(X[:, 2:6], axis=1, keepdims=True)
    q, dq = X[:, 2:6] / norm, Xdot[:, 2:6] / norm
    dq = dq - q * np.sum(q * dq, axis=1, keepdims=True)
    w_rot = 2.0 * (q[:, :1] * dq[:, 1:] - dq[:, :1] * q[:, 1:] + np.cross(q[:, 1:], dq[:, 1:]))
    r, omega, rate = p[1], U[:, 0], Udot[:, 0]
    w = _spin(X, omega, r)
    dw = np.column_stack([(rate * X[:, 0] + omega * Xdot[:, 0]) / r,
                          (rate * X[:, 1] + omega * Xdot[:, 1]) / r, np.zeros(len(X))])
    a0 = np.zeros((len(X), model.nv))
    a0[:, vh] = rate
    a0[:, va + 3:va + 6] = np.einsum("nji,nj->ni", _rotations(q), dw + np.cross(w, w_rot))
    return a0
