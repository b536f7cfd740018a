"""The Sphericle's dynamic models for the equation-level check (:mod:`crossval.core.equations`).

``analytic:dynamic``                    route A of the derivation (Kane's equations in the
                                        quasi-velocities nu = [w_sx, w_sy, w_uy, w_uz])
``analytic:dynamic(printed N)``         the same with the print's N_i(j,j) = 0 (its nu_j^2
                                        terms dropped): deliberately wrong
``analytic:dynamic(printed inertia)``   the same with the print's M-bar, which leaves out the
                                        cart's I_ux and I_uy: deliberately wrong

State x = [x, y, q_s (4), q_u (4), nu (4)], inputs (u_f [N], u_tau [N m]) = the ctrl of
``drive_forward`` and ``drive_turn``.  The state map is the twin's own (:func:`.twin.
qpos_from_state`; ``qvel`` its inverse of :func:`.twin.state_from`), the shell centre at
height rho: ``qvel = [rho nu_2, -rho nu_1, 0, R_s^T w_s, 0, nu_3, nu_4]`` is linear in nu with
``J`` depending on R_s only, and at held nu its time derivative is zero (the body-frame
angular velocity of a body turning at a constant world rate is constant: d/dt (R^T w) =
-R^T (w x w) = 0; the ball joint's rate is constant in the cart frame).  The side-slip damper
is a device on the cart's forbidden axis: its velocity must be zero at the model's states.
"""
from __future__ import annotations

import math
from functools import partial

import mujoco
import numpy as np

from analytic.sphericle.compiled import dynamic_rhs, parameter_vector
from analytic.sphericle.dynamics import param_tuple
from analytic.held.rows import rhs_rows
from analytic.sphericle.inertia import forces, forces_rows, mass_matrices, mass_matrix
from analytic.sphericle.params import PARAM_NAMES
from analytic.sphericle.rotations import quat_mul, quat_to_mat
from crossval.core.equations import (EquationModel, EquationSpec, ExpectedDefect, ExpectedTerm,
                                     Sample, TwinMap, evenly)
from crossval.core.mjcf import load_model

from .sides import ANALYTIC, MODEL_INPUTS, PRINTED_N
from .twin import qpos_from_state

SPEEDS = ("w_sx", "w_sy", "w_uy", "w_uz")
PRINTED_INERTIA = "analytic:dynamic(printed inertia)"
NOTES = {"w_sx": "shell rate about world x", "w_sy": "shell rate about world y",
         "w_uy": "cart rate about its axle, relative to the shell",
         "w_uz": "cart rate about its radial axis, relative to the shell"}
#: the box: quasi-velocities [rad/s]; the inputs over the actuators' ctrlrange (N, N m)
RATE, FORCE, TORQUE = 5.0, 5.0, 1.0
BOX = ("every orientation of shell and cart (uniform unit quaternions: the equations hold in "
       "any, the hanging cart is a premise of runs), quasi-velocities within +-5 rad/s (the "
       "scenarios stay within 2 rad/s), u_f within +-5 N and u_tau within +-1 N m (the "
       "actuators' control ranges)")
DEVICE = "no_side_slip"


def _quat(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _draw(rng: np.random.Generator) -> Sample:
    x = np.concatenate([rng.uniform(-1.0, 1.0, 2), _quat(rng), _quat(rng),
                        rng.uniform(-RATE, RATE, 4)])
    return Sample(0.0, x, np.array([rng.uniform(-FORCE, FORCE), rng.uniform(-TORQUE, TORQUE)]))


def _along(ref, n: int) -> list[Sample]:
    X = np.column_stack([ref["xy"], ref["shell_quat"], ref["cart_quat"], ref["nu"]])
    U = np.column_stack([ref.inputs[name] for name in MODEL_INPUTS])
    return [Sample(float(ref.time[i]), X[i], U[min(i, len(U) - 1)]) for i in evenly(len(X), n)]


def _rotation(q) -> np.ndarray:
    """The rotation matrix of a (normalized) quaternion, by MuJoCo's own routine."""
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, np.asarray(q, float) / math.sqrt(float(q @ q)))
    return out.reshape(3, 3)


def _jacobian(rho, t, x, tau) -> np.ndarray:
    Rs_T = _rotation(x[2:6]).T
    J = np.zeros((9, 4))
    J[0, 1], J[1, 0] = rho, -rho
    J[3:6, 0], J[3:6, 1] = Rs_T[:, 0], Rs_T[:, 1]
    J[7, 2] = J[8, 3] = 1.0
    return J


def _rotations(Q: np.ndarray) -> np.ndarray:
    """:func:`_rotation` of each row of ``Q`` (N, 4) -> (N, 3, 3)."""
    out = np.empty((len(Q), 3, 3))
    for k, q in enumerate(Q):
        out[k] = _rotation(q)
    return out


def _jacobians(rho, T, X, TAU) -> np.ndarray:
    """:func:`_jacobian` at every row (N, 9, 4)."""
    Rs_T = np.swapaxes(_rotations(X[:, 2:6]), 1, 2)
    J = np.zeros((len(T), 9, 4))
    J[:, 0, 1], J[:, 1, 0] = rho, -rho
    J[:, 3:6, 0], J[:, 3:6, 1] = Rs_T[:, :, 0], Rs_T[:, :, 1]
    J[:, 7, 2] = J[:, 8, 3] = 1.0
    return J


def _put(rho, acts, model, data, t, x, tau) -> None:
    data.qpos[:] = qpos_from_state(model, x, rho)
    data.qvel[:] = _jacobian(rho, t, x, tau) @ x[10:14]
    data.ctrl[acts] = tau


def _put_many(rho, acts, model, T, X, TAU) -> dict:
    """:func:`_put` at every row."""
    qpos = np.tile(model.qpos0, (len(T), 1))
    qpos[:, :2], qpos[:, 2] = X[:, :2], rho
    qs = X[:, 2:6] / np.linalg.norm(X[:, 2:6], axis=1, keepdims=True)
    qpos[:, 3:7] = qs
    qpos[:, 7:11] = quat_mul((qs * [1, -1, -1, -1]).T, X[:, 6:10].T).T
    qvel = np.einsum("kvn,kn->kv", _jacobians(rho, T, X, TAU), X[:, 10:14])
    ctrl = np.zeros((len(T), model.nu))
    ctrl[:, acts] = TAU
    return {"qpos": qpos, "qvel": qvel, "ctrl": ctrl}


def _rhs(rhs, p, t, x, tau):
    """The generated right-hand side (its Python text) at one state, on plain floats."""
    out = np.empty(14)
    rhs(float(t), np.asarray(x, float).tolist(), np.asarray(tau, float).tolist(),
        np.asarray(p, float).tolist(), out)
    return out


def _rhs_many(rows, p, T, X, TAU):
    """The right-hand side at every row at once."""
    return rows(T, X, TAU, p)


def _many(rhs, p):
    """The many-state form of a generated right-hand side, where its code runs on arrays."""
    rows = rhs_rows(rhs)
    return partial(_rhs_many, rows, p) if rows is not None else None


def _mass(P, t, x, tau):
    return mass_matrix(_rotation(x[6:10]), P)


def _mass_many(P, T, X, TAU):
    return mass_matrices(_rotations(X[:, 6:10]), P)


def _printed_inertia_rhs(correct, P, P0, fbar, t, x, tau):
    """The correct model's kinematics; dnu/dt from the print's M-bar (I_ux = I_uy = 0)."""
    out = correct(t, x, tau)
    R = _rotation(x[6:10])
    out[10:14] = np.linalg.solve(mass_matrix(R, P0), fbar @ tau - forces(R, x[10:14], P))
    return out


def _printed_inertia_rhs_many(correct, P, P0, fbar, T, X, TAU):
    """:func:`_printed_inertia_rhs` at every row."""
    out = correct(T, X, TAU)
    R = _rotations(X[:, 6:10])
    b = TAU @ fbar.T - forces_rows(R, X[:, 10:14], P)
    out[:, 10:14] = np.linalg.solve(mass_matrices(R, P0), b[:, :, None])[:, :, 0]
    return out


def _rows(delta: np.ndarray, scale: float) -> tuple[int, ...]:
    """Equations (rows) where a model differs from the derivation, at a generic state."""
    return tuple(int(i) for i in np.flatnonzero(np.max(np.abs(delta), axis=-1) > 1e-9 * scale))


def spec(params, paths, references) -> EquationSpec:
    path = paths[0]
    model = load_model(path)
    acts = [model.actuator(name).id for name in MODEL_INPUTS]
    rho = params.shell_radius
    twin = TwinMap("mujoco", path, partial(_put, rho, acts), jacobian=partial(_jacobian, rho),
                   drift=lambda t, x, tau, xdot: np.zeros(9), devices=(DEVICE,),
                   put_many=partial(_put_many, rho, acts),
                   jacobian_many=partial(_jacobians, rho))
    P = param_tuple(params)
    P0 = tuple(0.0 if n in ("I_ux", "I_uy") else v for n, v in zip(PARAM_NAMES, P))
    fbar = params.input_matrix
    pv = parameter_vector(params)
    rhs = {printed: dynamic_rhs(printed, python=True) for printed in (False, True)}
    correct = partial(_rhs, rhs[False], pv)
    correct_many = _many(rhs[False], pv)
    # where the deliberately wrong models differ, at a generic state (seeded)
    probe = np.random.default_rng(7)
    R, nu = quat_to_mat(_quat(probe)), probe.uniform(-1, 1, 4)
    Mb = mass_matrix(R, P)
    n_rows = _rows((forces(R, nu, P) - forces(R, nu, P, printed_n=True))[:, None],
                   float(np.max(np.abs(forces(R, nu, P)))))
    m_rows = _rows(Mb - mass_matrix(R, P0), float(np.max(np.abs(Mb))))

    def make(label, rhs, many, expected=None, description="", inertia=P):
        return EquationModel(label, SPEEDS, ("rad/s",) * 4, (10, 11, 12, 13), MODEL_INPUTS, rhs,
                             (twin,), _draw, _along, mass_matrix=partial(_mass, inertia),
                             expected=expected, description=description, equation_notes=NOTES,
                             family="route A", rhs_many=many,
                             mass_matrix_many=partial(_mass_many, inertia))
    models = (
        make(ANALYTIC, correct, correct_many,
             description="route A (Kane's equations in the quasi-velocities)"),
        make(PRINTED_N, partial(_rhs, rhs[True], pv), _many(rhs[True], pv),
             ExpectedDefect(tuple(ExpectedTerm(SPEEDS[i], "velocity",
                                               "even in the speeds (Coriolis, centrifugal)")
                                  for i in n_rows),
                            "the print's N_i(j,j) = 0 drops the squared quasi-velocity terms of "
                            "n1 (an erratum of the paper's N)"),
             "route A with the print's N (no nu_j^2 terms)"),
        make(PRINTED_INERTIA, partial(_printed_inertia_rhs, correct, P, P0, fbar),
             partial(_printed_inertia_rhs_many, correct_many, P, P0, fbar)
             if correct_many else None,
             ExpectedDefect(tuple(ExpectedTerm(SPEEDS[i], "inertia", "*") for i in m_rows),
                            "the print's M-bar leaves out the cart's I_ux and I_uy (the "
                            "errata table's I_ux = I_uy = 0)"),
             "route A with the print's M-bar (I_ux = I_uy = 0)", inertia=P0))
    return EquationSpec(models, BOX)
