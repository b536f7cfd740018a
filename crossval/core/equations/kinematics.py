"""The kinematic half of the check: do the model's velocities satisfy MuJoCo's constraints,
and is the state map consistent with itself?

*Constraints.* At the model's state, MuJoCo's equality rows and the rows of every contact
the model rolls on (closer than the twin's ``contact_distance``, or penetrating) must see
zero velocity: ``J_efc qvel = 0`` (MuJoCo's ``efc_vel``; a contact's rows as MuJoCo forms
them, the relative velocity at the contact point in the contact frame), in m/s or rad/s.
MuJoCo puts a contact's point midway between the two surfaces, ``|dist|/2`` from each, where
two rolling bodies' velocities differ by ``|omega_rel| |dist|/2``: that much of a
translational row is the contact's depth at the mapped configuration (a soft contact's
penetration, a polyline's chord), not the model's kinematics, and is allowed; so is
``|omega_rel|`` times the twin's ``contact_offset``, how far a faceted device moves the
contact point along the surface.  A wrong rolling constraint shows here, not in the dynamics (the dynamics are
then those of the wrong constraint, projected consistently).  Contacts are looked up with a
detection margin of the twin's ``contact_distance`` on a private copy of the compiled model,
so that a contact exactly at touching (distance 0) is found; the copy is used for nothing
else.  Actuators that realize a constraint (a stiff damper, named as the twin's
``devices``) must see zero velocity too.

*The state map.* ``qvel`` must be the time derivative of ``qpos`` along the model's flow
(``mj_differentiatePos`` of the mapped configurations, tenth-order central differences
with their error bound), and ``qvel`` must be affine in the model's speeds (``qvel(u) =
J u + qvel(0)``, with the system's closed-form J where it has one). Where the system gives
the velocity-product term ``a0 = d qvel/dt`` in closed form, it must match the map's own
differences along the flow (compared in speed units: times the flow's time scale). A free
joint's angular velocity written in the world frame instead of the body frame, a sign
convention flipped, or a closed form that is not the map's derivative fails here.
"""
from __future__ import annotations

import copy
from typing import NamedTuple

import mujoco
import numpy as np

from . import many, stencil
from .mapped import Mapped, fields_of, lookup
from .probe import TwinProbe
from .spec import Sample

_CONTACT_TYPES = {int(mujoco.mjtConstraint.mjCNSTR_CONTACT_ELLIPTIC),
                  int(mujoco.mjtConstraint.mjCNSTR_CONTACT_FRICTIONLESS),
                  int(mujoco.mjtConstraint.mjCNSTR_CONTACT_PYRAMIDAL)}
_EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)


class KinematicState(NamedTuple):
    """One checked state's map residuals, by name (m/s or rad/s), and its many-state forms'
    differences from the one-state forms (relative, :mod:`.many`)."""

    map_residuals: dict[str, float]
    map_scale: float
    map_bound: float
    many_forms: dict[str, float]


def _name(m: mujoco.MjModel, obj, i: int, fallback: str) -> str:
    name = mujoco.mj_id2name(m, obj, i)
    return name if name else f"{fallback} {i}"


class KinematicProbe:
    """The constraint and map checks of one model against one twin."""

    def __init__(self, probe: TwinProbe):
        self.probe = probe
        twin = probe.twin
        self.m = copy.deepcopy(probe.m)
        self.m.geom_margin[:] = twin.contact_distance
        self.m.geom_gap[:] = 0.0
        self.m.pair_margin[:] = twin.contact_distance
        self.m.pair_gap[:] = 0.0
        self.d = mujoco.MjData(self.m)
        mujoco.mj_resetData(self.m, self.d)
        self._views = fields_of(self.d)
        #: each geom's family name (:func:`_family`), looked up once
        self._families = [_family(_name(self.m, mujoco.mjtObj.mjOBJ_GEOM, g, "geom"))
                          for g in range(self.m.ngeom)]
        self._jacs = [(np.zeros((3, self.m.nv)), np.zeros((3, self.m.nv))) for _ in range(2)]
        #: each geom pair's record key (:meth:`_rolling_contacts`), made once
        self._keys: dict[tuple[int, int], str] = {}
        self._equalities = bool(self.m.neq)
        self.devices = []
        for name in twin.devices:
            i = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if i < 0:
                raise ValueError(f"{twin.path}: no actuator {name!r} (named as a device)")
            self.devices.append((name, i))

    def constraints(self, mapped: Mapped) -> list[dict[str, tuple[float, float]]]:
        """Per mapped state, ``{name: (velocity, allowance)}``: the largest |J_efc qvel| of each
        equality and near contact (m/s; a contact's torsional and rolling rows in rad/s) and
        each device's speed, with the part a contact's depth explains (below). States a model
        of the same family mapped to before, bit for bit, are not evaluated again."""
        def compute(index):
            out = np.empty(len(index), object)
            for i, k in enumerate(index):
                mapped.write(k, self._views, self.d)
                out[i] = self._constraints()
            return (out,)
        return list(lookup(self.probe.shared, "constraints", mapped.rows(), compute,
                           (np.empty(0, object),))[0])

    def _constraints(self) -> dict[str, tuple[float, float]]:
        """The constraint velocities of the state the map has just written into ``self.d``."""
        m, d = self.m, self.d
        # the position stages (collision, the constraint rows) and the velocity stage (efc_vel =
        # J_efc qvel, actuator_velocity): the rows' velocities without solving for their forces
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_fwdVelocity(m, d)
        out: dict[str, tuple[float, float]] = {}

        def add(key, v, allowance):
            old = out.get(key, (0.0, 0.0))
            out[key] = (_larger(old[0], v), _larger(old[1], allowance))
        if self._equalities:
            for row in np.flatnonzero(d.efc_type[:d.nefc] == _EQUALITY):
                name = _name(m, mujoco.mjtObj.mjOBJ_EQUALITY, int(d.efc_id[row]), "#")
                add("equality " + name, abs(float(d.efc_vel[row])), 0.0)
        kept = self._rolling_contacts()
        if kept:
            offset = self.probe.twin.contact_offset
            con = d.contact                   # each field read once: a view per access
            pos, geom, dist, frames, dims = con.pos, con.geom, con.dist, con.frame, con.dim
            for i, key in kept:
                v, w = self._relative(pos[i], geom[i])
                allowance = float(np.sqrt(w @ w)) * (abs(float(dist[i])) / 2.0 + offset)
                frame, dim = frames[i].reshape(3, 3), int(dims[i])
                rows = np.abs(frame @ v)
                trans = float(rows.max() if dim > 1 else rows[0])
                if dim >= 4:
                    trans = _larger(trans, abs(float(frame[0] @ w)))
                if dim >= 6:
                    trans = _larger(trans, float(np.abs(frame[1:] @ w).max()))
                add(key, trans, allowance)
        for name, i in self.devices:
            add(f"device {name}", abs(float(d.actuator_velocity[i])), 0.0)
        return out

    def _rolling_contacts(self):
        """The contacts the model rolls on, as (index into ``d.contact``, key): of each pair of
        geom families (``front_edge_12`` is of ``front_edge``), the nearest, and those within a
        thousandth of ``contact_distance`` of it (a ball over a vertex of a capsule chain touches
        both capsules); each nearer than ``contact_distance`` or penetrating."""
        d = self.d
        if not d.ncon:
            return ()
        limit = self.probe.twin.contact_distance
        dist, geoms = d.contact.dist, d.contact.geom
        near = np.flatnonzero(~(dist > limit))
        if not len(near):
            return ()
        groups: dict[str, list] = {}
        keys = self._keys
        for i, (g1, g2) in zip(near.tolist(), geoms[near].tolist()):
            key = keys.get((g1, g2))
            if key is None:
                key = keys[(g1, g2)] = f"contact {self._families[g1]}/{self._families[g2]}"
            groups.setdefault(key, []).append(i)
        out = []
        for key, cs in groups.items():
            nearest = min(dist[i] for i in cs)
            out += [(i, key) for i in cs if dist[i] <= nearest + 1e-3 * limit]
        return out

    def _relative(self, pos, geoms) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and angular velocity (world) of geom 2's body relative to geom 1's at the
        contact point ``pos``: MuJoCo's contact rows (``mj_jacDifPair``) before the frame."""
        m, d = self.m, self.d
        (jp1, jr1), (jp2, jr2) = self._jacs
        mujoco.mj_jac(m, d, jp1, jr1, pos, int(m.geom_bodyid[geoms[0]]))
        mujoco.mj_jac(m, d, jp2, jr2, pos, int(m.geom_bodyid[geoms[1]]))
        q = d.qvel
        return jp2 @ q - jp1 @ q, jr2 @ q - jr1 @ q

    def state_maps(self, samples: list[Sample], candidates: list
                   ) -> list[tuple[dict[str, float], float, float, float]]:
        """Per sample, ``({check: residual}, scale, bound, step)`` of the map's self-consistency
        (``candidates[r]``: the flow step candidates of sample ``r``; ``step`` the one used)."""
        probe, model = self.probe, self.probe.model
        R, nv = len(samples), probe.m.nv
        if R == 0:
            return []
        T = np.array([s.t for s in samples], float)
        X = np.array([np.asarray(s.x, float) for s in samples], float).reshape(R, -1)
        TAU = np.array([np.asarray(s.tau, float) for s in samples], float).reshape(
            R, len(model.inputs))
        XDOT = model.rhs_rows(T, X, TAU)
        qvel = probe.qvels(T, X, TAU)
        dq, bound, step = stencil.best_rows(probe.along_flow(T, X, TAU, XDOT, "qpos"),
                                            candidates, nv)
        U = X[:, list(model.speed_index)]
        q0 = probe.qvels(T, model.set_speeds_many(X, np.zeros_like(U)), TAU)
        J = probe.jacobians(T, X, TAU)
        scale = np.maximum(1.0, np.max(np.abs(qvel), axis=1, initial=0.0))
        out = {"qvel is the rate of qpos": _largest(dq - qvel),
               "qvel affine in the speeds": _largest(qvel - np.einsum("kvn,kn->kv", J, U) - q0)}
        bound = np.max(bound, axis=1, initial=0.0)
        if probe.twin.drift is not None:
            # the closed-form velocity-product term against the map's own differences, carried
            # into speed units by the flow's time scale 1/(1 + largest rate) [s]
            closed = probe.drifts(T, X, TAU, XDOT, None)[0]
            fd, fd_bound, _ = probe.drift_differences(T, X, TAU, XDOT, [(h,) for h in step])
            time_scale = 1.0 / (1.0 + np.max(np.abs(XDOT), axis=1, initial=0.0))
            out[DRIFT_CHECK] = _largest(closed - fd) * time_scale
            bound = np.maximum(bound, np.max(fd_bound, axis=1, initial=0.0) * time_scale)
        return [({k: float(v[r]) for k, v in out.items()}, float(scale[r]), float(bound[r]),
                 float(step[r])) for r in range(R)]


def _largest(v: np.ndarray) -> np.ndarray:
    """The largest magnitude of each row."""
    return np.max(np.abs(v), axis=1, initial=0.0)


#: the name of the map check of a closed-form velocity-product term (where a system gives one)
DRIFT_CHECK = "closed-form J'u matches the map's differences"


def _larger(a: float, b: float) -> float:
    """The larger of two velocities; NaN wins (Python's ``max`` would drop it)."""
    if a != a or b != b:
        return float("nan")
    return a if a >= b else b


def _family(geom: str) -> str:
    """A geom name without a trailing index (``front_edge_12`` -> ``front_edge``): one row per
    family of capsules rather than one per capsule."""
    head, sep, tail = geom.rpartition("_")
    return head if sep and tail.isdigit() else geom


#: the state map's self-consistency, relative to the largest speed (at least 1 m/s or rad/s)
MAP_TOLERANCE = (1e-10, "the tenth-order difference of qpos along the flow is exact to about "
                        "1e-13 of the speeds (its bound is stated); a map whose qvel is not the "
                        "rate of its qpos (a free joint's angular velocity in the world frame, a "
                        "flipped sign) is off by order 1")


def summarise(states: list[dict[str, tuple[float, float]]]) -> dict[str, tuple[float, ...]]:
    """Per constraint over the states that have it (each state's ``{name: (velocity,
    allowance)}``): the largest velocity beyond its allowance, the largest velocity and the
    largest allowance (NaN stays NaN)."""
    rows: dict[str, list] = {}
    for state in states:
        for name, pair in state.items():
            rows.setdefault(name, []).append(pair)
    out = {}
    for name, pairs in rows.items():
        a = np.array(pairs, float)
        out[name] = (float(np.max(np.maximum(0.0, a[:, 0] - a[:, 1]))), float(np.max(a[:, 0])),
                     float(np.max(a[:, 1])))
    return out


def kinematic_records(system: str, model, twin, runs: list[dict[str, tuple[float, ...]]],
                      states: list[KinematicState], wall_s: float):
    """The two kinematics records of one (model, twin): MuJoCo's constraints (``runs``: each
    run of samples' :func:`summarise`), the state map (``states``: the checked states)."""
    from .records import EquationRecord, EquationTerm

    tol = twin.kinematic_tolerance
    names = sorted({k for run in runs for k in run})
    terms = []
    for name in names:
        got = np.array([run[name] for run in runs if name in run], float)
        v, raw, allow = (float(np.max(got[:, i])) for i in range(3))        # NaN stays NaN
        depth = (f"; {raw:.3g} before the contact depth's allowance (up to {allow:.3g})"
                 if allow > 0.0 else "")
        flagged = not v <= tol.limit
        text = (f"the model's velocities violate MuJoCo's {name}: up to {v:.3g} m/s (rad/s for "
                f"a rotation row){depth}" if flagged else f"{name} holds ({v:.1e} m/s or rad/s{depth})")
        terms.append(EquationTerm("kinematics", name, v, v, None, flagged, text))
    worst = float(np.max([t.value for t in terms], initial=0.0))
    flagged = [t.text for t in terms if t.flagged]
    text = "; ".join(flagged) if flagged else (
        f"every constraint holds at the model's velocities (largest {worst:.1e} m/s or rad/s)"
        if terms else "no equality or contact of the twin is near the model's configuration")
    constraints = EquationRecord(system, model.label, twin.twin, "constraints", "kinematics",
                                 "m/s or rad/s", worst, 1.0, worst, worst, float(tol.limit),
                                 "largest constraint velocity [m/s or rad/s]", 0.0,
                                 worst <= tol.limit, False, text, tuple(terms), tol.reason, wall_s)
    limit, reason = MAP_TOLERANCE
    mterms = []
    mapped = [s for s in states if s.map_residuals]
    for name in mapped[0].map_residuals:
        rel = float(np.max([s.map_residuals[name] / s.map_scale for s in mapped]))
        v = float(np.max([s.map_residuals[name] for s in mapped]))
        flagged = not rel <= limit
        text = (f"the state map fails: {name} is off by up to {v:.3g} m/s or rad/s" if flagged
                else f"{name} ({rel:.1e} of the speeds)")
        mterms.append(EquationTerm("kinematics", name, v, rel, None, flagged, text))
    value = float(np.max([t.value for t in mterms]))
    mterms += many.terms([s for s in states if s.many_forms])
    rel = float(np.max([t.relative for t in mterms]))
    bound = float(np.max([s.map_bound / s.map_scale for s in mapped]))
    text = "; ".join(t.text for t in mterms if t.flagged) or (
        f"the state map is consistent ({rel:.1e} of the speeds)")
    mapping = EquationRecord(system, model.label, twin.twin, "state map", "kinematics",
                             "m/s or rad/s", value, 1.0, rel, rel, limit,
                             "largest map residual relative to the speeds (and of a many-state "
                             "form to its one-state form)", bound,
                             rel <= limit and bound <= limit / 10.0, False, text, tuple(mterms),
                             reason, wall_s)
    return [constraints, mapping]
