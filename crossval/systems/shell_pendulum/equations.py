"""The shell pendulum's formulations for the equation-level check (:mod:`crossval.core.equations`).

Every formulation A-F (state ``[q1, q2, q1', q2']`` in its own coordinates, generated
right-hand side and mass matrix) and its excess-reaction-torque variant, against both twins.
The right-hand side is the text numba compiles for the runs
(:mod:`analytic.shell_pendulum.compiled`), run here as Python, state by state and on arrays
of states at once (:mod:`analytic.held.rows`): the check needs no numba.  The state map is
the twins' own (:meth:`.twin.ShellPendulumSim.write_state`) after
``[theta_b, theta_p] = S q``; it is linear in the rates with constant coefficients, so its
Jacobian is exact (the map at unit rates) and ``d qvel/dt`` at held rates is zero.

The excess variant adds the reaction torque ``-tau`` on the shell a second time: its input
term in the equation of coordinate ``q_i`` is ``-S[0, i] tau`` too many, which the check must
name (coefficient ``-S[0, i]``: -1 in the ball's equation of formulation C, 0 in the other).
"""
from __future__ import annotations

from functools import partial

import mujoco
import numpy as np

from analytic.shell_pendulum.compiled import parameter_vector, python_rhs
from analytic.shell_pendulum.formulations import FORMULATIONS
from analytic.held.rows import rhs_rows
from analytic.shell_pendulum.inertia import mass_matrices, mass_matrix
from analytic.shell_pendulum.numeric import numeric_model
from crossval.core.equations import (EquationModel, EquationSpec, ExpectedDefect, ExpectedTerm,
                                     Sample, TwinMap, evenly)
from crossval.core.mjcf import load_model

from .scenarios import INPUT
from .twin import ShellPendulumSim

SPEEDS = ("theta_1", "theta_2")
#: the random states' box: absolute angles, rates [rad/s], motor torque [N m]
ANGLE, RATE, TORQUE = np.pi, 10.0, 5.0
BOX = ("every configuration (both absolute angles over [-pi, pi]: the equations hold at any "
       "angle, the premise of a hanging pendulum concerns runs, not equations), absolute rates "
       "within +-10 rad/s and motor torques within +-5 N m (the scenarios stay within 6 rad/s "
       "and 2 N m)")


#: draws are rounded to multiples of 2^-20 (rad, rad/s): the formulations' coordinate changes
#: (integer matrices) are then exact, so every formulation sees the same physical states bit for
#: bit, and MuJoCo evaluates each once for all six
GRID = 2.0 ** -20


def _draw(S_inv: np.ndarray, rng: np.random.Generator) -> Sample:
    """A state in the physical box, in the coordinates of the formulation with ``S^-1``."""
    theta = np.round(rng.uniform(-ANGLE, ANGLE, 2) / GRID) * GRID
    rate = np.round(rng.uniform(-RATE, RATE, 2) / GRID) * GRID
    tau = rng.uniform(-TORQUE, TORQUE, 1)
    return Sample(0.0, np.concatenate([S_inv @ theta, S_inv @ rate]), tau)


def _draw_many(S_inv: np.ndarray, rng: np.random.Generator, n: int) -> list[Sample]:
    """``n`` successive :func:`_draw` at once (the same five uniform numbers per state, in
    order: the same states bit for bit)."""
    low = np.array([-ANGLE, -ANGLE, -RATE, -RATE, -TORQUE])
    u = rng.uniform(low, -low, (n, 5))
    theta = np.round(u[:, :2] / GRID) * GRID
    rate = np.round(u[:, 2:4] / GRID) * GRID
    X = np.column_stack([theta @ S_inv.T, rate @ S_inv.T])
    return [Sample(0.0, X[k], u[k, 4:5].copy()) for k in range(n)]


def _along(conv: np.ndarray, ref, n: int) -> list[Sample]:
    """``n`` states of the reference run (formulation C) in another formulation's coordinates,
    each with the torque held from that instant (the last one's: the last period's)."""
    states = ref["states"]
    torque = ref.inputs[INPUT]
    out = []
    for i in evenly(len(states), n):
        s = states[i]
        u = torque[min(i, len(torque) - 1)] if len(torque) else 0.0
        out.append(Sample(float(ref.time[i]), np.concatenate([conv @ s[:2], conv @ s[2:]]),
                          np.array([u])))
    return out


def _rhs(rhs, p, t, x, tau):
    """The generated right-hand side (its Python text) at one state, on plain floats."""
    out = np.empty(4)
    rhs(float(t), np.asarray(x, float).tolist(), np.asarray(tau, float).tolist(),
        np.asarray(p, float).tolist(), out)
    return out


def _rhs_many(rows, p, T, X, TAU):
    """The right-hand side at every row at once."""
    return rows(T, X, TAU, p)


def _mass(name, p, t, x, tau):
    return mass_matrix(name, x[0], x[1], p)


def _mass_many(name, p, T, X, TAU):
    return mass_matrices(name, X[:, 0], X[:, 1], p)


def _put(sim: ShellPendulumSim, S: tuple, model, data, t, x, tau) -> None:
    (a, b), (c, d) = S                  # [theta_b, theta_p] = S q, written out (a hot path)
    q1, q2, w1, w2 = x
    sim.write_state(data, (a * q1 + b * q2, c * q1 + d * q2), (a * w1 + b * w2, c * w1 + d * w2))
    data.ctrl[sim.layout.motor] = tau[0] / sim.layout.motor_gain


def _put_many(sim: ShellPendulumSim, S: tuple, model, T, X, TAU) -> dict:
    """:func:`_put` at every row (the same arithmetic, element by element)."""
    (a, b), (c, d) = S
    q1, q2, w1, w2 = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    theta = np.column_stack([a * q1 + b * q2, c * q1 + d * q2])
    rates = np.column_stack([a * w1 + b * w2, c * w1 + d * w2])
    qpos, qvel = sim.write_states(theta, rates)
    ctrl = np.zeros((len(T), sim.model.nu))
    ctrl[:, sim.layout.motor] = TAU[:, 0] / sim.layout.motor_gain
    return {"qpos": qpos, "qvel": qvel, "ctrl": ctrl}


def _twin_maps(form, paths) -> tuple[TwinMap, ...]:
    out = []
    S = form.S
    for path in paths:
        sim = ShellPendulumSim(load_model(path), path)
        data = mujoco.MjData(sim.model)
        cols = []
        for e in np.eye(2):              # the map at unit absolute rates: its exact Jacobian
            mujoco.mj_resetData(sim.model, data)
            sim.write_state(data, (0.0, 0.0), tuple(e))
            cols.append(data.qvel.copy())
        J = np.column_stack(cols) @ S
        zero = np.zeros(sim.model.nv)
        S_rows = tuple(map(tuple, S.tolist()))
        out.append(TwinMap(f"mujoco_{sim.layout.kind}", path, partial(_put, sim, S_rows),
                           put_many=partial(_put_many, sim, S_rows),
                           jacobian=J, drift=zero))           # a linear map: constant
    return tuple(out)


def _model(params, paths, name: str, excess: bool, maps) -> EquationModel:
    form = FORMULATIONS[name]
    numeric = numeric_model(name, params, excess)
    p = parameter_vector(numeric)
    conv = form.S_inv @ FORMULATIONS["C"].S
    expected = None
    if excess:
        coef = -form.S[0]
        expected = ExpectedDefect(
            tuple(ExpectedTerm(SPEEDS[i], "input", INPUT, float(coef[i])) for i in range(2)
                  if coef[i] != 0.0),
            "the model adds the motor's reaction torque -tau on the shell a second time "
            "(the paper's excess-reaction-torque error)")
    return EquationModel(
        numeric.label, SPEEDS, ("rad/s", "rad/s"), (2, 3), (INPUT,),
        partial(_rhs, python_rhs(name), p), maps,
        partial(_draw, np.round(form.S_inv)), partial(_along, conv),
        rhs_many=(partial(_rhs_many, rows, p) if (rows := rhs_rows(python_rhs(name))) else None),
        draw_many=partial(_draw_many, np.round(form.S_inv)),
        mass_matrix=partial(_mass, name, params.as_tuple()),
        mass_matrix_many=partial(_mass_many, name, params.as_tuple()),
        expected=expected,
        description=f"formulation {name}" + (" with the excess reaction torque" if excess else ""),
        equation_notes={"theta_1": form.q1, "theta_2": form.q2}, family="formulations")


def spec(params, paths) -> EquationSpec:
    """Formulations A-F and their excess variants against every given twin."""
    # a formulation and its excess variant share one map (and so MuJoCo's evaluations)
    maps = {name: _twin_maps(FORMULATIONS[name], paths) for name in FORMULATIONS}
    models = [_model(params, paths, name, False, maps[name]) for name in FORMULATIONS]
    models += [_model(params, paths, name, True, maps[name]) for name in FORMULATIONS]
    return EquationSpec(tuple(models), BOX)
