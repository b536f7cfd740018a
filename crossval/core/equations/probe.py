"""MuJoCo's equations of motion at an analytic model's state, through the model's state map.

At a state ``(t, x, tau)`` of the model, the map puts MuJoCo at ``qpos(q, t)``, ``qvel = J u +
j0`` and the inputs' ``ctrl``.  MuJoCo then gives its joint-space inertia ``M``
(``mj_fullM``), the bias forces ``qfrc_bias`` (Coriolis, centrifugal, gravity),
``qfrc_passive`` (damping, springs) and ``qfrc_actuator``.  The model's accelerations
``u'`` give MuJoCo's along the admissible motions, ``qacc = J u' + a0`` with ``a0`` the
time derivative of ``qvel`` along the flow at held speeds (``J' u`` plus the rheonomic
terms), and the residual of the model's equations is

    r = J^T (M qacc + qfrc_bias - qfrc_passive - qfrc_actuator).

Ideal constraint and contact forces do no work on admissible motions (``J^T J_c^T = 0``), so
they are absent: contact softness, the solver and the timestep do not enter.

The dynamics quantities are computed by MuJoCo's own pipeline stages without collision
(kinematics, com, tendons, ``mj_makeM``, transmission, ``mj_fwdVelocity``,
``mj_fwdActuation``): collision and constraints do not change them.  The position stages
run once per mapped configuration: states that differ only in speeds and inputs (the
structured states of :mod:`.structured`) reuse them.  The kinematic check
(:mod:`.kinematics`) runs the position and velocity stages with collision on its own data.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..mjcf import load_model
from . import stencil
from .mapped import Inputs, Mapped, Shared, Terms, from_many, from_put
from .spec import EquationModel, TwinMap, shaped


@dataclass
class Forces:
    """MuJoCo's terms at one state, in joint space (nv,), and the inertia (nv, nv)."""

    M: np.ndarray
    bias: np.ndarray
    passive: np.ndarray
    actuator: np.ndarray


@dataclass
class Batch:
    """MuJoCo's side at many states, stacked (first axis: the state).

    ``udot`` (N, n) the model's speed rates; ``J`` (N, nv, n); ``a0``, ``a0_bound`` (N, nv)
    the velocity-product term along the flow and its difference bound; ``M`` (N, nv, nv);
    ``bias``, ``passive``, ``actuator`` (N, nv); ``steps`` (N,) the flow steps used.
    """

    udot: np.ndarray
    J: np.ndarray
    a0: np.ndarray
    a0_bound: np.ndarray
    M: np.ndarray
    bias: np.ndarray
    passive: np.ndarray
    actuator: np.ndarray
    steps: np.ndarray
    _terms: dict | None = None

    def terms(self) -> dict[str, np.ndarray]:
        """The projected terms (N, n), signed so that ``r = sum of them``:
        ``r = J^T (M (J u' + a0) + bias - passive - actuator)`` (computed once)."""
        if self._terms is None:
            self._terms = self._project()
        return self._terms

    def _project(self) -> dict[str, np.ndarray]:
        J = self.J
        Ju = np.einsum("kvn,kn->kv", J, self.udot)
        return {"inertia": project(J, _times(self.M, Ju)),
                "drift": project(J, _times(self.M, self.a0)),
                "bias": project(J, self.bias),
                "passive": -project(J, self.passive),
                "actuator": -project(J, self.actuator)}

    def reduced_inertia(self) -> np.ndarray:
        """``J^T M J`` (N, n, n)."""
        return np.swapaxes(self.J, 1, 2) @ self.M @ self.J

    def scale(self) -> np.ndarray:
        """Per state and equation, the scale its residual is judged against (N, n).

        The largest of the equation's terms, counted component by component (``|J|^T |v|``
        for v in M qacc, bias, passive, actuator: the sizes rounding acts on), floored by
        the other equations' scales carried into its units through the reduced inertia
        (:func:`inertia_floor`): an equation whose own terms all vanish (the free spin of a
        ball) is judged against the motion it is part of, not against rounding noise.
        """
        A = np.abs(self.J)
        qacc = np.einsum("kvn,kn->kv", self.J, self.udot) + self.a0
        vs = [_times(self.M, qacc), self.bias, self.passive, self.actuator]
        own = np.max(np.stack([project(A, np.abs(v)) for v in vs]), axis=0)
        return inertia_floor(own, self.reduced_inertia())

    def bound(self) -> np.ndarray:
        """The difference step's error bound on ``r`` (N, n)."""
        return project(np.abs(self.J), _times(np.abs(self.M), self.a0_bound))


def _times(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``M_k v_k`` for every state k: (N, a, b) and (N, b) -> (N, a)."""
    return np.einsum("kvw,kw->kv", M, v)


def project(J: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``J_k^T v_k`` for every state k: (N, nv, n) and (N, nv) -> (N, n)."""
    return np.einsum("kvn,kv->kn", J, v)


def inertia_floor(scale: np.ndarray, M_reduced: np.ndarray, power: float = 0.5) -> np.ndarray:
    """``max(s_i, sqrt(M_ii) max_j s_j / sqrt(M_jj))`` per state (force units; ``power=-0.5``
    gives the same for accelerations, ``s_i sqrt(M_ii)`` being comparable across equations).

    ``r_i / sqrt(M_ii)`` has the same unit for every equation (kg^1/2 m s^-2), so this is the
    largest term of the whole state expressed in equation i's unit.
    """
    d = np.sqrt(np.abs(np.diagonal(M_reduced, axis1=1, axis2=2)))
    d = np.where(d > 0.0, d, 1.0) ** (2.0 * power)
    return np.maximum(scale, d * np.max(scale / d, axis=1, keepdims=True))


class TwinProbe:
    """One analytic model and one twin: MuJoCo's projected equations at the model's states.

    The states come as rows (``T`` (K,), ``X`` (K, n_x), ``TAU`` (K, n_inputs)); every step is
    taken over all rows at once where the model and the map allow it (``rhs_many``,
    ``put_many``), else state by state through ``rhs`` and ``put``.
    """

    def __init__(self, model: EquationModel, twin: TwinMap, shared: Shared | None = None):
        self.model, self.twin = model, twin
        self.m = load_model(twin.path)
        self.d = mujoco.MjData(self.m)
        self._inputs = Inputs(self.m, self.d)
        self._terms = Terms(self.m, twin.path)
        #: MuJoCo's evaluations shared with the other models of this model's family (None: alone)
        self.shared = shared
        self._speeds = np.asarray(model.speed_index, int)
        #: the pair's :class:`.kinematics.KinematicProbe`, made by the check on first use
        self.kinematic = None

    # -- the map, one state ------------------------------------------------------------------
    def put(self, t: float, x: np.ndarray, tau: np.ndarray) -> None:
        self._inputs.reset()
        self.d.time = t
        self.twin.put(self.m, self.d, t, x, tau)

    def jacobian(self, t, x, tau) -> np.ndarray:
        """``J = d qvel / d u`` (nv, n_speeds) at one state (:meth:`jacobians`)."""
        return self.jacobians(np.array([t], float), np.asarray(x, float)[None],
                              np.asarray(tau, float).reshape(1, -1))[0]

    # -- the map, many states ----------------------------------------------------------------
    def mapped(self, T, X, TAU) -> Mapped:
        """What the map writes at every row (``put_many`` where the twin has it)."""
        if self.twin.put_many is not None:
            got = self.twin.put_many(self.m, T, X, TAU)
            return from_many(self._inputs, got, T, str(self.twin.path))
        return from_put(self._inputs, self.twin.put, self.m, T, X, TAU)

    def qvels(self, T, X, TAU) -> np.ndarray:
        return np.asarray(self.mapped(T, X, TAU).fields["qvel"], float)

    def jacobians(self, T, X, TAU) -> np.ndarray:
        """``J = d qvel / d u`` (K, nv, n_speeds): the system's closed form, else differences of
        the map in each speed, taken at zero speeds (exact to rounding for a map affine in the
        speeds, as a state map is; :mod:`.kinematics` checks the affinity)."""
        model, K, nv = self.model, len(T), self.m.nv
        n = len(self._speeds)
        if self.twin.jacobian_many is not None:
            return shaped(self.twin.jacobian_many(T, X, TAU), (K, nv, n),
                           f"{self.twin.path}: jacobian_many")
        if self.twin.constant_jacobian:
            J = shaped(self.twin.jacobian, (nv, n), f"{self.twin.path}: jacobian")
            return np.broadcast_to(J, (K, nv, n))
        if self.twin.jacobian is not None:
            out = np.empty((K, nv, n))
            for k in range(K):
                out[k] = self.twin.jacobian(T[k], X[k], TAU[k])
            return out
        blocks = [model.set_speeds_many(X, np.zeros((K, n)))]
        for j in range(n):
            e = np.zeros((K, n))
            e[:, j] = 1.0
            blocks.append(model.set_speeds_many(X, e))
        q = self.qvels(np.tile(T, n + 1), np.concatenate(blocks), np.tile(TAU, (n + 1, 1)))
        q = q.reshape(n + 1, K, nv)
        return np.stack([q[1 + j] - q[0] for j in range(n)], axis=2)

    def flows(self, T, X, TAU, XDOT, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times, states and inputs after ``s`` (K,) seconds along the flow at held speeds
        (first order in the coordinates: enough for a first derivative); inputs held, or moved
        along their own rates where the model has them (``input_flow``)."""
        model = self.model
        s = np.asarray(s, float)
        if model.input_flow is not None:
            rates = np.array([np.asarray(model.input_flow(tau), float) for tau in TAU], float)
            TAU = np.asarray(TAU, float) + s[:, None] * rates.reshape(np.shape(TAU))
        U = np.asarray(X, float)[:, self._speeds]
        return T + s, model.set_speeds_many(np.asarray(X, float) + s[:, None] * XDOT, U), TAU

    def along_flow(self, T, X, TAU, XDOT, of: str = "qvel"):
        """``central_at(rows, h)`` for :func:`.stencil.best_rows`: the tenth-order derivative of
        the mapped ``qvel`` (or, ``of="qpos"``, of ``qpos`` through ``mj_differentiatePos``)
        along the flow."""
        m = self.m

        def central_at(rows, h):
            R = len(rows)
            s = np.concatenate([sign * k * h for k in stencil.POINTS for sign in (1.0, -1.0)])
            reps = 2 * len(stencil.POINTS)
            t, x, tau = self.flows(np.tile(T[rows], reps), np.tile(X[rows], (reps, 1)),
                                   np.tile(TAU[rows], (reps, 1)), np.tile(XDOT[rows], (reps, 1)),
                                   s)
            got = self.mapped(t, x, tau)
            if of == "qvel":
                f = np.asarray(got.fields["qvel"], float)
            else:
                base = np.asarray(self.mapped(T[rows], X[rows], TAU[rows]).fields["qpos"], float)
                qpos = np.asarray(got.fields["qpos"], float)
                f = np.empty((len(qpos), m.nv))
                for i in range(len(qpos)):
                    mujoco.mj_differentiatePos(m, f[i], 1.0, base[i % R], qpos[i])
            f = f.reshape(len(stencil.POINTS), 2, R, -1)
            at = {k: (f[i, 0], f[i, 1]) for i, k in enumerate(stencil.POINTS)}
            return stencil.central_rows(at, h)
        return central_at

    def drifts(self, T, X, TAU, XDOT, candidates) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a0, bound, step)`` (K, nv), (K, nv), (K,): ``d qvel/dt`` along the flow at held
        speeds and inputs; the system's closed form (bound and step 0), else central differences
        of the map with the best of row ``k``'s ``candidates[k]`` steps."""
        K, nv = len(T), self.m.nv
        if self.twin.drift_many is not None:
            a0 = shaped(self.twin.drift_many(T, X, TAU, XDOT), (K, nv),
                         f"{self.twin.path}: drift_many")
            return a0, np.zeros((K, nv)), np.zeros(K)
        if self.twin.constant_drift:
            a0 = shaped(self.twin.drift, (nv,), f"{self.twin.path}: drift")
            return np.broadcast_to(a0, (K, nv)), np.zeros((K, nv)), np.zeros(K)
        if self.twin.drift is not None:
            a0 = np.empty((K, nv))
            for k in range(K):
                a0[k] = self.twin.drift(T[k], X[k], TAU[k], XDOT[k])
            return a0, np.zeros((K, nv)), np.zeros(K)
        return self.drift_differences(T, X, TAU, XDOT, candidates)

    def drift_differences(self, T, X, TAU, XDOT, candidates):
        """:meth:`drifts` by the map's differences, whether or not the system has a closed form
        (the map check compares the two)."""
        return stencil.best_rows(self.along_flow(T, X, TAU, XDOT), candidates, self.m.nv)

    # -- MuJoCo's terms ----------------------------------------------------------------------
    def forces(self, t, x, tau) -> Forces:
        """MuJoCo's inertia and forces at one mapped state (no collision, no constraints)."""
        got = self._terms.at(self.mapped(np.array([t], float), np.asarray(x, float)[None],
                                         np.asarray(tau, float).reshape(1, -1)))
        return Forces(*(v[0] for v in got))

    def evaluate(self, T, X, TAU, group: np.ndarray, candidates=None) -> tuple[Batch, Mapped]:
        """MuJoCo's side at every row, and what the map wrote there.

        ``group`` (K,) numbers the rows that share their configuration and time (one sample and
        the states the split derives from it, :mod:`.structured`), consecutive rows: the map's
        Jacobian is taken once per group and input vector (it is independent of the speeds), and
        the group's first row chooses the flow step the others use. ``candidates[k]``: the flow
        step candidates of row ``k`` instead (a sequence of steps each).
        """
        model = self.model
        XDOT = model.rhs_rows(T, X, TAU)
        udot = XDOT[:, self._speeds]
        first, inverse = distinct(group, TAU)
        J = self.jacobians(T[first], X[first], TAU[first])[inverse]
        if self.twin.drift is not None:
            a0, bound, steps = self.drifts(T, X, TAU, XDOT, None)
        else:
            if candidates is None:
                candidates = self._group_steps(T, X, TAU, XDOT, group)
            a0, bound, steps = self.drift_differences(T, X, TAU, XDOT, candidates)
        mapped = self.mapped(T, X, TAU)
        M, bias, passive, actuator = self._terms.at(mapped, self.shared)
        return Batch(udot, J, a0, bound, M, bias, passive, actuator, steps), mapped

    def _group_steps(self, T, X, TAU, XDOT, group) -> list:
        """Each row's flow step candidates: the group's first row chooses among those of its own
        rates (:func:`.stencil.flow_steps`), the others use its choice."""
        heads = np.flatnonzero(np.r_[True, group[1:] != group[:-1]])
        own = [stencil.flow_steps(float(np.max(np.abs(XDOT[k]), initial=0.0))) for k in heads]
        _, _, h = self.drift_differences(T[heads], X[heads], TAU[heads], XDOT[heads], own)
        chosen = np.repeat(h, np.diff(np.r_[heads, len(group)]))
        return [(float(c),) for c in chosen]


def distinct(group: np.ndarray, TAU: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(first, inverse)``: the first row of each distinct (group, input vector), in the order
    of the rows, and each row's index into those (input vectors told apart bit for bit)."""
    K = len(group)
    if K == 0:
        return np.zeros(0, int), np.zeros(0, int)
    key = np.ascontiguousarray(np.column_stack([np.asarray(group, np.int64).view(np.float64),
                                                np.asarray(TAU, float).reshape(K, -1)]))
    rows = key.view(np.dtype((np.void, key.dtype.itemsize * key.shape[1]))).ravel()
    _, index, inv = np.unique(rows, return_index=True, return_inverse=True)
    order = np.argsort(index)
    rank = np.empty(len(index), int)
    rank[order] = np.arange(len(index))
    return index[order], rank[inv.ravel()]
