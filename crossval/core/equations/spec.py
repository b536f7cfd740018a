"""What a system gives the equation-level check: its analytic models, their maps to MuJoCo, a box.

The check compares an analytic model's equations of motion with MuJoCo's own at one state
(:mod:`.projection`).  For that it needs, per analytic model, the model's right-hand side and
where its independent speeds sit in its state, and per MuJoCo twin the model's *state map*:
the function that puts MuJoCo at the model's state (``qpos``, ``qvel``, ``ctrl``) -- the same
map the animation's ghost and a user's ``to_mujoco`` already are.  Everything else (the
Jacobian of the map, the velocity-product term along the flow, the projection, the split
into terms) the core does once, for every system.

Units: SI.  Time [s]; a model's state and inputs in its own units; the equation of speed
``i`` is in the generalized force of that speed (N m for an angular rate in rad/s, N for a
speed in m/s) when the model has a mass matrix, and in its rate (rad/s^2, m/s^2) when it
has none (then the check compares accelerations).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np

from ..records import Tolerance

#: the kinds of a term (also the ``kind`` values of the JSON layout; other tools read them)
TERM_KINDS = ("configuration", "input", "velocity", "inertia", "kinematics")
#: the kinds of a record
RECORD_KINDS = ("dynamics", "kinematics")

_FORCE_UNITS = {"rad/s": "N m", "m/s": "N"}
_RATE_UNITS = {"rad/s": "rad/s^2", "m/s": "m/s^2"}


def force_unit(speed_unit: str) -> str:
    """The generalized force conjugate to a speed: ``"N m"`` for rad/s, ``"N"`` for m/s."""
    if speed_unit in _FORCE_UNITS:
        return _FORCE_UNITS[speed_unit]
    return f"N or N m (per {speed_unit})" if speed_unit else "N or N m"


def rate_unit(speed_unit: str) -> str:
    """The unit of a speed's time derivative: ``"rad/s^2"``, ``"m/s^2"``..."""
    return _RATE_UNITS.get(speed_unit, f"({speed_unit})/s" if speed_unit else "speed/s")


class Sample(NamedTuple):
    """One state of an analytic model: time [s], state ``x`` (the model's layout), inputs."""

    t: float
    x: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True)
class TwinMap:
    """How one analytic model's states are put into one MuJoCo twin.

    Parameters
    ----------
    twin : str
        The twin's label, as in ``summary.json`` (``"mujoco_planar"``).
    path : Path
        Its MJCF file (compiled with plain ``MjModel.from_xml_path``).
    put : callable
        ``put(model, data, t, x, tau)`` sets ``qpos``, ``qvel``, ``ctrl`` (and ``time``) of
        ``data`` at the analytic state: the system's own state map.
    jacobian : callable or array, optional
        ``jacobian(t, x, tau) -> J`` (nv, n_speeds): the map's derivative of ``qvel`` in the
        model's independent speeds, where the system has it in closed form; by default it
        is taken from ``put`` (central differences, exact for a map affine in the speeds).
        An array: the same J at every state (a map linear in the speeds with constant
        coefficients; the check tests ``qvel = J u + qvel(0)`` at every 20th state).
    drift : callable or array, optional
        ``drift(t, x, tau, xdot) -> a0`` (nv,): ``d qvel/dt`` along the model's flow with
        the speeds held (J'u plus the rheonomic terms), in closed form; by default by
        central differences of ``put`` along the flow, with a stated error bound. An array:
        the same a0 at every state (zero for a constant J), compared with the differences
        like a function.
    kinematic_tolerance : Tolerance
        The largest constraint velocity (m/s or rad/s) MuJoCo's constraints may show at the
        model's velocities, with its reason (rounding for an exact realization; the
        geometric ripple of a device otherwise).
    contact_distance : float
        [m] A MuJoCo contact closer than this (or penetrating) at the model's configuration is
        one the model rolls on: its rows enter the kinematic check. Default 1e-6 m: a soft
        contact's static penetration is 1e-8 to 1e-6 m, and a state map may place the
        geometry at it.
    contact_offset : float
        [m] How far along the surface a faceted device (a capsule chain for a curved edge)
        may move MuJoCo's contact point from the ideal one: the contact rows are allowed
        ``|omega_rel| (|dist|/2 + contact_offset)`` (:mod:`.kinematics`). Default 0.
    devices : tuple of str
        Actuators that realize a constraint of the model (a stiff damper on an axis the model
        forbids): their velocity must be zero at the model's velocities.
    put_many : callable, optional
        ``put_many(model, t, X, tau) -> {field: array}``: the same map at many states at once
        (``t`` (N,), ``X`` (N, n_x), ``tau`` (N, n_inputs)), as arrays of the ``MjData`` fields
        it writes, each (N, size of the field): ``qpos``, ``qvel``, ``ctrl``... (the fields of
        :data:`.mapped.NAMES`, and ``time``); a field not given keeps its value after
        ``mj_resetData``. A speed-up only: by default ``put`` is called state by state; the
        check compares the two at every 20th sample, at each state it derives from it (the
        "state map" record, :mod:`.many`).
    jacobian_many, drift_many : callable, optional
        ``jacobian`` and ``drift`` at many states at once: ``jacobian_many(t, X, tau)`` (N,
        nv, n_speeds), ``drift_many(t, X, tau, Xdot)`` (N, nv); speed-ups compared with the
        one-state forms like ``put_many``.
    """

    twin: str
    path: Path
    put: Callable[..., None]
    jacobian: Callable[..., np.ndarray] | np.ndarray | None = None
    drift: Callable[..., np.ndarray] | np.ndarray | None = None
    kinematic_tolerance: Tolerance = Tolerance(
        1e-12, "rounding: the map's velocities satisfy an exactly realized constraint to "
               "double precision (1e-16 relative of speeds of order 1-10 m/s), with a margin")
    contact_distance: float = 1e-6
    contact_offset: float = 0.0
    devices: tuple[str, ...] = ()
    put_many: Callable[..., dict] | None = None
    jacobian_many: Callable[..., np.ndarray] | None = None
    drift_many: Callable[..., np.ndarray] | None = None

    def __post_init__(self):
        for many, one in (("jacobian_many", "jacobian"), ("drift_many", "drift")):
            if getattr(self, many) is not None and getattr(self, one) is None:
                raise ValueError(f"{self.twin}: {many} without {one} (the one-state form it "
                                 "is checked against)")
            value = getattr(self, one)
            if value is not None and not callable(value):
                if getattr(self, many) is not None:
                    raise ValueError(f"{self.twin}: {many} beside a constant {one}")
                constant = np.array(value, float)
                constant.setflags(write=False)
                object.__setattr__(self, one, constant)

    @property
    def constant_jacobian(self) -> bool:
        """Whether ``jacobian`` is one array for every state."""
        return self.jacobian is not None and not callable(self.jacobian)

    @property
    def constant_drift(self) -> bool:
        """Whether ``drift`` is one array for every state."""
        return self.drift is not None and not callable(self.drift)


@dataclass(frozen=True)
class ExpectedTerm:
    """A term a deliberately wrong model is expected to show: its equation, kind and name,
    and (for a linear term) its coefficient."""

    equation: str
    kind: str
    name: str
    coefficient: float | None = None


@dataclass(frozen=True)
class ExpectedDefect:
    """What a deliberately wrong model shipped by a system must be found to get wrong.

    The model's records pass when the check flags exactly these terms (and nothing else),
    each coefficient within ``coefficient_tolerance`` of the expected one.
    """

    terms: tuple[ExpectedTerm, ...]
    reason: str
    coefficient_tolerance: Tolerance = Tolerance(
        1e-9, "the defect is exact (a term counted twice, dropped or mistyped): its "
              "coefficient is known to rounding; 1e-9 leaves room for the attribution's "
              "differences")


@dataclass(frozen=True)
class EquationModel:
    """One analytic model's equations of motion, as the check sees them.

    Parameters
    ----------
    label : str
        The model's label, as in ``summary.json`` (``"analytic_C"``).
    speeds : tuple of str
        Its independent speeds; equation ``i`` is the equation of motion of ``speeds[i]``
        (the record's ``equation``).
    speed_units : tuple of str
        Their units (``"rad/s"``, ``"m/s"``).
    speed_index : tuple of int
        Where the speeds are in the state ``x``.
    inputs : tuple of str
        The input channels, in the order of ``tau``.
    rhs : callable
        ``rhs(t, x, tau) -> dx/dt`` (the model's own right-hand side).
    twins : tuple of TwinMap
        The twins this model is checked against, each with the model's state map.
    draw : callable
        ``draw(rng) -> Sample``: one seeded random state in the system's box.
    along : callable, optional
        ``along(reference, n) -> list of Sample``: ``n`` states evenly spaced along a
        reference trajectory (the result of the system's ``simulate_reference``), in this
        model's coordinates (:func:`evenly` picks the indices).
    mass_matrix : callable, optional
        ``mass_matrix(t, x, tau) -> M`` (n_speeds, n_speeds): the model's own mass matrix in its
        independent speeds (equations ``M u' = f``); a function of the time, the configuration
        and the inputs (a prescribed coordinate may be one), not of the speeds: the check
        evaluates it once per input vector of a sample's structured states. Without it the
        check compares accelerations and cannot tell an inertia error from the others.
    with_speeds : callable, optional
        ``with_speeds(x, u) -> x'``: the state with its independent speeds replaced by ``u``
        (dependent rates recomputed); default: ``x[speed_index] = u``.
    expected : ExpectedDefect, optional
        Set for a deliberately wrong model (``expected_defect: true``).
    description : str
        One line: what the model is.
    equation_notes : mapping, optional
        A short gloss per speed, e.g. ``{"theta_1": "ball absolute angle"}``.
    input_flow : callable, optional
        ``input_flow(tau) -> dtau/dt`` where inputs carry their own rates (a model input
        ``dX/dt`` is the rate of input ``X``): the map's velocity-product term then follows the
        inputs along the flow too; default: inputs held.
    with_speeds_many : callable, optional
        ``with_speeds_many(X, U) -> X'`` (N, n_x): ``with_speeds`` at many states at once;
        a speed-up compared with ``with_speeds`` like ``rhs_many``.
    draw_many : callable, optional
        ``draw_many(rng, n) -> list of Sample``: ``n`` successive ``draw(rng)`` at once, the same
        states bit for bit (the check compares the first few with ``draw``'s).
    rhs_many : callable, optional
        ``rhs_many(t, X, tau) -> dX/dt`` (N, n_x): ``rhs`` at many states at once (``t`` (N,),
        ``X`` (N, n_x), ``tau`` (N, n_inputs)). A speed-up only: by default ``rhs`` is called
        state by state; the check compares the two like ``TwinMap.put_many``.
    mass_matrix_many : callable, optional
        ``mass_matrix_many(t, X, tau) -> M`` (N, n_speeds, n_speeds): ``mass_matrix`` at many
        states at once; a speed-up only, compared with ``mass_matrix`` like ``rhs_many``.
    family : str, optional
        Models of one family are drawn at the same physical states (their ``draw`` consumes
        the seeded generator the same way) and are checked together, sharing MuJoCo's
        evaluations where they map to the same MuJoCo state; default: the model alone.
    """

    label: str
    speeds: tuple[str, ...]
    speed_units: tuple[str, ...]
    speed_index: tuple[int, ...]
    inputs: tuple[str, ...]
    rhs: Callable[[float, np.ndarray, np.ndarray], np.ndarray]
    twins: tuple[TwinMap, ...]
    draw: Callable[[np.random.Generator], Sample]
    along: Callable[[Any, int], list[Sample]] | None = None
    mass_matrix: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None
    with_speeds: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    expected: ExpectedDefect | None = None
    description: str = ""
    equation_notes: dict = field(default_factory=dict)
    family: str | None = None
    input_flow: Callable[[np.ndarray], np.ndarray] | None = None
    rhs_many: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
    draw_many: Callable[[np.random.Generator, int], list[Sample]] | None = None
    with_speeds_many: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    mass_matrix_many: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None

    def __post_init__(self):
        n = len(self.speeds)
        if len(self.speed_units) != n or len(self.speed_index) != n:
            raise ValueError(f"{self.label}: {n} speeds, {len(self.speed_units)} units, "
                             f"{len(self.speed_index)} indices")
        if not self.twins:
            raise ValueError(f"{self.label}: no twin to check the equations against")
        for many, one in (("with_speeds_many", "with_speeds"),
                          ("mass_matrix_many", "mass_matrix")):
            if getattr(self, many) is not None and getattr(self, one) is None:
                raise ValueError(f"{self.label}: {many} without {one} (the one-state form it "
                                 "is checked against)")

    def set_speeds(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The state ``x`` with its independent speeds set to ``u``."""
        if self.with_speeds is not None:
            return np.asarray(self.with_speeds(x, u), float)
        out = np.array(x, float)
        out[list(self.speed_index)] = u
        return out

    def speeds_of(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, float)[list(self.speed_index)]

    def set_speeds_many(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """:meth:`set_speeds` row by row: (N, n_x) and (N, n_speeds) -> (N, n_x)."""
        if self.with_speeds_many is not None:
            return shaped(self.with_speeds_many(X, U), np.shape(X),
                         f"{self.label}: with_speeds_many")
        if self.with_speeds is not None:
            return np.array([self.set_speeds(x, u) for x, u in zip(X, U)], float).reshape(
                np.shape(X))
        out = np.array(X, float)
        out[:, list(self.speed_index)] = U
        return out

    def rhs_rows(self, T: np.ndarray, X: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        """``dX/dt`` (N, n_x) at every row: ``rhs_many`` where the model has it, else ``rhs``
        state by state."""
        if len(T) == 0:
            return np.zeros(np.shape(X))
        if self.rhs_many is not None:
            return shaped(self.rhs_many(T, X, TAU), np.shape(X), f"{self.label}: rhs_many")
        return np.array([np.asarray(self.rhs(t, x, tau), float)
                         for t, x, tau in zip(T, X, TAU)], float).reshape(np.shape(X))

    def mass_rows(self, T: np.ndarray, X: np.ndarray, TAU: np.ndarray) -> np.ndarray:
        """The mass matrices (N, n, n) at every row (``mass_matrix_many`` or ``mass_matrix``)."""
        n = len(self.speed_index)
        if len(T) == 0:
            return np.zeros((0, n, n))
        if self.mass_matrix_many is not None:
            return shaped(self.mass_matrix_many(T, X, TAU), (len(T), n, n),
                         f"{self.label}: mass_matrix_many")
        return np.array([np.asarray(self.mass_matrix(t, x, tau), float)
                         for t, x, tau in zip(T, X, TAU)], float).reshape(len(T), n, n)

    @property
    def units(self) -> tuple[str, ...]:
        """The unit of each equation's residual."""
        if self.mass_matrix is not None:
            return tuple(force_unit(u) for u in self.speed_units)
        return tuple(rate_unit(u) for u in self.speed_units)


#: the tolerance of a correct model's equations: rounding
RELATIVE_TOLERANCE = Tolerance(
    1e-12, "double-precision rounding: every term is a sum of products exact to 1.1e-16 "
           "relative; 1e-12 of the largest term leaves a factor 10^4 for cancellation among "
           "the terms and for the difference step's stated error bound")


@dataclass(frozen=True)
class EquationSpec:
    """A system's answer to the equation-level check.

    Parameters
    ----------
    models : tuple of EquationModel
    box : str
        The reason of the random states' box (what ranges, and why they are enough).
    tolerance : Tolerance
        The relative tolerance of every equation and term (default: rounding).
    """

    models: tuple[EquationModel, ...]
    box: str
    tolerance: Tolerance = RELATIVE_TOLERANCE

    def __post_init__(self):
        labels = [m.label for m in self.models]
        if len(set(labels)) != len(labels):
            raise ValueError(f"equation models with the same label: {labels}")


def shaped(value, shape: tuple, what: str) -> np.ndarray:
    """``value`` as floats of ``shape``, or a one-line error naming ``what``."""
    out = np.asarray(value, float)
    if out.shape != tuple(shape):
        raise ValueError(f"{what} returned shape {out.shape}, not {tuple(shape)}")
    return out


def evenly(count: int, n: int) -> np.ndarray:
    """``n`` indices evenly spaced over ``count`` samples (first and last included), unique."""
    if count <= 0 or n <= 0:
        return np.zeros(0, int)
    return np.unique(np.linspace(0, count - 1, n).round().astype(int))


def uniform(rng: np.random.Generator, low: Sequence[float], high: Sequence[float]) -> np.ndarray:
    """One draw from the box ``[low, high]`` (a helper for the systems' ``draw``)."""
    return rng.uniform(np.asarray(low, float), np.asarray(high, float))
