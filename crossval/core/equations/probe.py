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
from .spec import EquationModel, Sample, TwinMap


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

    samples: list[Sample]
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


class Shared:
    """MuJoCo's evaluations shared by the models of one family checked against one twin.

    Looked up first by the model's own state and map (a model and its deliberately wrong
    variant in the same coordinates: no map call at all), then by the mapped MuJoCo state
    (``time, qpos, qvel, ctrl, act, qfrc_applied``: the formulations of one mechanism, drawn at
    the same physical states, map to the same MuJoCo state bit for bit).
    """

    def __init__(self):
        self.by_state: dict = {}
        self.by_mapped: dict = {}

    @staticmethod
    def state_key(kind: str, twin, t, x, tau) -> tuple:
        return (kind, id(twin), float(t), np.asarray(x, float).tobytes(),
                np.asarray(tau, float).tobytes())

    @staticmethod
    def mapped_key(kind: str, d) -> tuple:
        return (kind, d.time, d.qpos.tobytes(), d.qvel.tobytes(), d.ctrl.tobytes(),
                d.act.tobytes(), d.qfrc_applied.tobytes(), d.mocap_pos.tobytes(),
                d.mocap_quat.tobytes())


class Inputs:
    """Restores the inputs of an ``MjData`` to their values after ``mj_resetData``: the fields
    a state map writes and MuJoCo's position, velocity and actuation stages read (``time``,
    ``qpos``, ``qvel``, ``act``, ``ctrl``, applied forces, mocap poses, active equalities, user
    and plugin state). Clearing the whole
    data (``mj_resetData``) costs as much as a model's size (12 us for the butterfly's 3,862
    geoms); this costs a few array copies."""

    NAMES = ("qpos", "qvel", "act", "ctrl", "qfrc_applied", "xfrc_applied", "mocap_pos",
             "mocap_quat", "eq_active", "userdata", "plugin_state")

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData):
        mujoco.mj_resetData(m, d)
        self.d = d
        arrays = (getattr(d, k, None) for k in self.NAMES)
        self.views = [a for a in arrays if a is not None and a.size]
        self.defaults = [v.copy() for v in self.views]

    def reset(self) -> None:
        self.d.time = 0.0
        for view, value in zip(self.views, self.defaults):
            view[...] = value


class TwinProbe:
    """One analytic model and one twin: MuJoCo's projected equations at the model's states."""

    def __init__(self, model: EquationModel, twin: TwinMap, shared: Shared | None = None):
        self.model, self.twin = model, twin
        self.m = load_model(twin.path)
        self.d = mujoco.MjData(self.m)
        self._inputs = Inputs(self.m, self.d)
        #: the data MuJoCo's terms are computed on: its position stages are those of the last
        #: configuration (qpos, mocap, time), kept while the configuration does not change
        self._dyn = mujoco.MjData(self.m)
        self._dyn_key = None
        self._M = np.zeros((self.m.nv, self.m.nv))
        # the arrays of both datas, fetched once (each attribute access builds a new view)
        names = ("qpos", "qvel", "ctrl", "act", "qfrc_applied", "xfrc_applied", "mocap_pos",
                 "mocap_quat", "qfrc_bias", "qfrc_passive", "qfrc_actuator")
        self._v = {k: getattr(self.d, k) for k in names}
        self._w = {k: getattr(self._dyn, k) for k in names}
        #: MuJoCo's evaluations shared with the other models of this model's family (None: alone)
        self.shared = shared
        self._jac_key, self._jac = None, None
        self._speeds = np.asarray(model.speed_index, int)

    # -- the map -------------------------------------------------------------------------
    def put(self, t: float, x: np.ndarray, tau: np.ndarray) -> None:
        self._inputs.reset()
        self.d.time = t
        self.twin.put(self.m, self.d, t, x, tau)

    def qvel(self, t, x, tau) -> np.ndarray:
        self.put(t, x, tau)
        return self.d.qvel.copy()

    def jacobian(self, t, x, tau) -> np.ndarray:
        """``J = d qvel / d u`` (nv, n_speeds): the system's closed form, else differences of
        the map in each speed, taken at zero speeds (exact to rounding for a map affine in the
        speeds, as a state map is; :mod:`.kinematics` checks the affinity). A differenced J is
        kept for the configuration, time and inputs it belongs to: the structured states of a
        sample share it."""
        if self.twin.jacobian is not None:
            return np.asarray(self.twin.jacobian(t, x, tau), float)
        model = self.model
        u = model.speeds_of(x)
        x0 = model.set_speeds(x, np.zeros_like(u))
        key = (float(t), x0.tobytes(), np.asarray(tau, float).tobytes())
        if self._jac_key == key:
            return self._jac
        base = self.qvel(t, x0, tau)
        J = np.empty((self.m.nv, len(u)))
        for j in range(len(u)):
            e = np.zeros_like(u)
            e[j] = 1.0
            J[:, j] = self.qvel(t, model.set_speeds(x, e), tau) - base
        self._jac_key, self._jac = key, J
        return J

    def flow(self, t, x, tau, xdot, s) -> tuple[float, np.ndarray, np.ndarray]:
        """Time, state and inputs after ``s`` seconds along the flow at held speeds (first order
        in the coordinates: enough for a first derivative); inputs held, or moved along their
        own rates where the model has them (``input_flow``)."""
        model = self.model
        if model.input_flow is not None:
            tau = np.asarray(tau, float) + s * np.asarray(model.input_flow(tau), float)
        return t + s, model.set_speeds(np.asarray(x, float) + s * np.asarray(xdot, float),
                                       model.speeds_of(x)), tau

    def drift(self, t, x, tau, xdot, steps) -> tuple[np.ndarray, np.ndarray, float]:
        """``(a0, bound, step)``: ``d qvel/dt`` along the flow at held speeds and inputs."""
        if self.twin.drift is not None:
            a0 = np.asarray(self.twin.drift(t, x, tau, xdot), float)
            return a0, np.zeros_like(a0), 0.0
        return self.drift_differences(t, x, tau, xdot, steps)

    def drift_differences(self, t, x, tau, xdot, steps) -> tuple[np.ndarray, np.ndarray, float]:
        """``(a0, bound, step)`` by central differences of the map along the flow, whether or not
        the system has a closed form (the map check compares the two)."""
        def qvel_at(s):
            return self.qvel(*self.flow(t, x, tau, xdot, s))
        return stencil.best_step(qvel_at, steps)

    # -- MuJoCo's terms ---------------------------------------------------------------------
    def forces(self, t, x, tau) -> Forces:
        """MuJoCo's inertia and forces at the mapped state (no collision, no constraints)."""
        out = Forces(np.empty((self.m.nv, self.m.nv)), *(np.empty(self.m.nv) for _ in range(3)))
        self._forces_into(t, np.asarray(x, float), np.asarray(tau, float), out.M, out.bias,
                          out.passive, out.actuator)
        return out

    def _forces_into(self, t, x, tau, M, bias, passive, actuator) -> None:
        """MuJoCo's terms at the mapped state, written into the given rows (the hot path)."""
        sh = self.shared
        if sh is not None:
            key = sh.state_key("forces", self.twin, t, x, tau)
            hit = sh.by_state.get(key)
            if hit is not None:
                M[:], bias[:], passive[:], actuator[:] = hit
                return
        m, d, dd, v, w = self.m, self.d, self._dyn, self._v, self._w
        self.put(t, x, tau)
        if sh is not None:
            mapped = sh.mapped_key("forces", d)
            hit = sh.by_mapped.get(mapped)
            if hit is not None:
                sh.by_state[key] = hit
                M[:], bias[:], passive[:], actuator[:] = hit
                return
        if self._dyn_key != d.time or not np.array_equal(w["qpos"], v["qpos"]) or (
                m.nmocap and not (np.array_equal(w["mocap_pos"], v["mocap_pos"])
                                  and np.array_equal(w["mocap_quat"], v["mocap_quat"]))):
            dd.time = d.time
            w["qpos"][:], w["mocap_pos"][:], w["mocap_quat"][:] = v["qpos"], v["mocap_pos"], v["mocap_quat"]
            mujoco.mj_kinematics(m, dd)
            mujoco.mj_comPos(m, dd)
            mujoco.mj_tendon(m, dd)
            mujoco.mj_makeM(m, dd)
            mujoco.mj_transmission(m, dd)
            mujoco.mj_fullM(m, dd, self._M)
            self._dyn_key = d.time
        if v["xfrc_applied"].any():
            raise ValueError(f"{self.twin.path}: the state map set xfrc_applied; put applied "
                             "forces into the model's equations, not into the map")
        w["qvel"][:], w["ctrl"][:], w["act"][:] = v["qvel"], v["ctrl"], v["act"]
        w["qfrc_applied"][:] = v["qfrc_applied"]
        mujoco.mj_fwdVelocity(m, dd)
        mujoco.mj_fwdActuation(m, dd)
        M[:], bias[:], actuator[:] = self._M, w["qfrc_bias"], w["qfrc_actuator"]
        np.add(w["qfrc_passive"], w["qfrc_applied"], out=passive)
        if sh is not None:
            sh.by_state[key] = sh.by_mapped[mapped] = (M.copy(), bias.copy(), passive.copy(),
                                                        actuator.copy())

    def _empty(self, samples: list[Sample]) -> Batch:
        N, n, nv = len(samples), len(self.model.speed_index), self.m.nv
        return Batch(list(samples), np.empty((N, n)), np.empty((N, nv, n)), np.zeros((N, nv)),
                     np.zeros((N, nv)), np.empty((N, nv, nv)), np.empty((N, nv)),
                     np.empty((N, nv)), np.empty((N, nv)), np.zeros(N))

    def _state_into(self, out: Batch, k: int, steps, J: np.ndarray | None) -> None:
        """Row ``k`` of ``out`` at its sample; ``steps``: the flow step candidates (None: from
        the sample's own rates); ``J``: the map's Jacobian when already known."""
        model = self.model
        t, x, tau = out.samples[k]
        x, tau = np.asarray(x, float), np.asarray(tau, float)
        xdot = np.asarray(model.rhs(t, x, tau), float)
        out.udot[k] = xdot[self._speeds]
        if J is None:
            jac = self.twin.jacobian
            J = jac(t, x, tau) if jac is not None else self.jacobian(t, x, tau)
        out.J[k] = J
        if self.twin.drift is not None:
            out.a0[k] = self.twin.drift(t, x, tau, xdot)
        else:
            st = steps if steps is not None else \
                stencil.flow_steps(float(np.max(np.abs(xdot), initial=0.0)))
            out.a0[k], out.a0_bound[k], out.steps[k] = self.drift(t, x, tau, xdot, st)
        self._forces_into(t, x, tau, out.M[k], out.bias[k], out.passive[k], out.actuator[k])

    def batch(self, samples: list[Sample], steps: list | None = None) -> Batch:
        """MuJoCo's side at every sample; ``steps[k]``: the flow step candidates of sample ``k``
        (default: chosen from the sample's own rates)."""
        out = self._empty(samples)
        for k in range(len(samples)):
            self._state_into(out, k, steps[k] if steps is not None else None, None)
        return out

    def grouped(self, groups: list[list[Sample]]) -> Batch:
        """MuJoCo's side at the states of each group, stacked group after group.

        The states of one group share their configuration and time (one sample and the states
        the split derives from it, :mod:`.structured`): MuJoCo's position stages run once per
        group, the map's Jacobian once per group and inputs (it is independent of the speeds),
        and the group's first state chooses the flow step the others use.
        """
        out = self._empty([s for g in groups for s in g])
        k = 0
        for group in groups:
            first = k
            jacobians: dict[bytes, np.ndarray] = {}
            for s in group:
                key = np.asarray(s.tau, float).tobytes()
                if k == first:
                    self._state_into(out, k, None, None)
                    h = float(out.steps[first])
                    steps = (h,) if h else None
                else:
                    self._state_into(out, k, steps, jacobians.get(key))
                if key not in jacobians:
                    jacobians[key] = out.J[k]
                k += 1
        return out
