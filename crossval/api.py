"""Bring your own model: a :class:`ModelSystem` made from a user's analytic model and MJCF.

A researcher gives

1. the analytic model: a :class:`analytic.mechanics.MechanicsModel` (from a
   ``sympy.physics.mechanics`` ``KanesMethod`` or ``LagrangesMethod``, with its
   nonholonomic constraints, turned into generated numeric code), or a plain
   ``f(t, x, u, p)`` through ``MechanicsModel.from_function``;
2. the MJCF file;
3. a parameter map from MJCF fields to the model's parameters, e.g.
   ``{"m": "body:ball.mass", "r": "geom:ball_geom.size[0]"}`` (the MJCF stays
   the single source of parameters);
4. the maps between the two sides: ``to_mujoco(model, data, t, x, u, p)`` puts
   MuJoCo at an analytic state, ``observe_mujoco(model, data) -> dict`` and
   ``observe_model(t, x, u, p) -> dict`` give the compared observables under the
   same names (``observe_mujoco`` sees ``data`` brought to its state by ``mj_forward``:
   poses, contacts and constraint forces of that instant, not of the step before);
   ``inputs`` maps each model input to its actuator, by name (a model input ``dX/dt``, the
   rate of channel ``X``, drives none: it is computed from the law, :mod:`.api_inputs`);
5. scenarios (:class:`~crossval.core.contract.Scenario` with ``initial`` the
   state as a mapping of state names) and tolerances, each with its reason.

and gets what a bundled robot has: ``harness.run``, records, a report section
and figures, premises, the timestep-convergence study, sweeps and variants,
``crossval run <name>`` (with ``--systems FILE.py``), the animation, and the
conformance checks (:func:`crossval.testing.check_conformance`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import mujoco
import numpy as np

from analytic.mechanics import MechanicsModel
from analytic.zoh import Adaptive

from .api_sides import _analytic, _analytic_side, _max_abs, _motion, _mujoco_side, _premise
from .api_sides import _study, _twin
from .core.contract import Checks, Comparison, Scenario, Side, System
from .core.errors import ModelError, SimulationError
from .core.mjcf import load_model
from .core.records import Tolerance
from .core.signals import steps_per_period
from .core.studies import ConvergenceSpec
from .core.trajectory import Trajectory

#: the reference integration: DOP853 at rtol 1e-12, restarted at every hold instant
REFERENCE = Adaptive("tight", "dop853", 1e-12, 1e-14)
_FIELD = re.compile(r"^(?P<kind>body|geom|joint|actuator|site):(?P<name>[^.\s]+)\.(?P<attr>\w+)"
                    r"(\[(?P<idx>\d+)\])?$|^opt\.(?P<opt>\w+)(\[(?P<oidx>\d+)\])?$")


def read_field(model: mujoco.MjModel, path: Path, ref: str) -> float:
    """One number of a compiled model by reference: ``"body:ball.mass"``, ``"geom:g.size[0]"``,
    ``"opt.gravity[2]"``; a ModelError naming the file and the reference otherwise."""
    m = _FIELD.match(ref)
    if not m:
        raise ModelError(path, f"parameter reference {ref!r}: expected KIND:NAME.FIELD[i] "
                         "(kind body, geom, joint, actuator, site) or opt.FIELD[i]")
    try:
        if m["opt"]:
            value, idx = getattr(model.opt, m["opt"]), m["oidx"]
        else:
            value, idx = getattr(getattr(model, m["kind"])(m["name"]), m["attr"]), m["idx"]
    except (KeyError, AttributeError) as exc:
        raise ModelError(path, f"parameter reference {ref!r}: {' '.join(str(exc).split())}") from None
    arr = np.atleast_1d(np.asarray(value, float))
    i = 0 if idx is None else int(idx)
    if i >= arr.size:
        raise ModelError(path, f"parameter reference {ref!r}: index {i} out of range ({arr.size})")
    if idx is None and arr.size > 1:
        raise ModelError(path, f"parameter reference {ref!r} is a vector: give an index")
    v = float(arr[i])
    if not np.isfinite(v):
        raise ModelError(path, f"parameter {ref} = {v} is not finite")
    return v


@dataclass(frozen=True)
class Premise:
    """An assumption of the analytic model, measured on the MuJoCo run.

    ``measure(trajectory) -> float`` on the twin's trajectory (its signals and
    diagnostics); judged against ``tolerance``.  Failing it puts the run outside
    the analytic model (exit 3), not in disagreement.
    """

    metric: str
    measure: Callable[[Trajectory], float]
    tolerance: Tolerance
    #: ``locate(trajectory) -> str``: where and when the premise was first left (optional)
    locate: Callable[[Trajectory], str] | None = None


@dataclass
class ModelSystem(System):
    """A :class:`~crossval.core.contract.System` assembled from a user's pieces (see the module)."""

    name: str
    title: str
    citation: str
    mjcf: Path
    model: MechanicsModel
    parameters: Mapping[str, str]
    inputs: Mapping[str, str]
    to_mujoco: Callable[..., None]
    observe_mujoco: Callable[[mujoco.MjModel, mujoco.MjData], Mapping[str, Any]]
    observe_model: Callable[..., Mapping[str, Any]]
    scenario_list: Sequence[Scenario]
    tolerances: Mapping[str, Tolerance]
    premise_list: Sequence[Premise] = ()
    validate: Callable[[mujoco.MjModel, Path], None] | None = None
    closed_form: Callable[[Any, Mapping[str, Any]], list] | None = None
    convergence: ConvergenceSpec | None = None
    units: Mapping[str, str] = field(default_factory=dict)
    integrator: Adaptive = REFERENCE
    animation_body: str | None = None
    #: bodies drawn as the analytic ghost (default: every moving body)
    ghost_bodies: Sequence[str] = ()
    #: markdown the user adds to the report section (e.g. what limits the agreement)
    notes: str = ""
    sweep_aliases: Mapping[str, Callable] = field(default_factory=dict)
    #: how an MJCF file is recognised as this system's (``{"body": (...), "actuator": (...),
    #: "text": (...)}``; default: the actuators of ``inputs``): two systems on one mechanism
    #: tell their files apart by a name one of them requires (:func:`crossval.systems.recognise`)
    required_names: Mapping[str, tuple[str, ...]] | None = None
    #: optional closed forms of ``to_mujoco``'s derivatives, for the equation check (default:
    #: central differences of ``to_mujoco``, exact to about 1e-12 of the terms, bound stated):
    #: ``state_map_jacobian(model, t, x, u, p) -> J``, d qvel / d(independent speeds), shape
    #: (nv, n_speeds); ``state_map_drift(model, t, x, u, p, xdot, udot) -> a0`` (nv,), d qvel/dt
    #: along the model's rates ``xdot`` with the speeds held and the inputs moving at ``udot``
    #: (zero for held inputs). The check compares each with the differences of ``to_mujoco``
    #: (at every 20th state, in its "state map" record).
    state_map_jacobian: Callable[..., np.ndarray] | None = None
    state_map_drift: Callable[..., np.ndarray] | None = None
    #: optional forms of the maps at N states at once, a speed-up of the equation check only
    #: (each compared with its one-state form at every 20th state): ``to_mujoco_many(model,
    #: t, X, U, p) -> {field: (N, size)}`` (the ``MjData`` fields ``to_mujoco`` writes: qpos,
    #: qvel, ctrl...), ``state_map_jacobian_many(model, t, X, U, p)`` (N, nv, n_speeds) and
    #: ``state_map_drift_many(model, t, X, U, p, Xdot, Udot)`` (N, nv); ``t`` (N,)
    to_mujoco_many: Callable[..., Mapping[str, np.ndarray]] | None = None
    state_map_jacobian_many: Callable[..., np.ndarray] | None = None
    state_map_drift_many: Callable[..., np.ndarray] | None = None

    def __post_init__(self):
        self.mjcf = Path(self.mjcf)
        self.models = (str(self.mjcf),)
        if self.required_names is None:
            self.required_names = {"body": (), "actuator": tuple(self.inputs.values())}
        self.actuator_channels = {a: ch for ch, a in self.inputs.items()}
        missing = [p for p in self.model.param_names if p not in self.parameters]
        if missing:
            raise ValueError(f"{self.name}: no MJCF field given for parameter(s) {missing}")
        from .api_inputs import check_wiring
        check_wiring(self.name, self.model.input_names, self.inputs)
        for many, one in (("state_map_jacobian_many", "state_map_jacobian"),
                          ("state_map_drift_many", "state_map_drift")):
            if getattr(self, many) is not None and getattr(self, one) is None:
                raise ValueError(f"{self.name}: {many} without {one} (the one-state form it "
                                 "is checked against)")
        self.animated_scenario = self.scenario_list[0].name if self.scenario_list else None

    def __hash__(self):
        return hash(self.name)

    # -- models -----------------------------------------------------------------------
    def model_paths(self) -> list[Path]:
        return [self.mjcf]

    def load(self, mjcf):
        model = load_model(mjcf)
        for a in self.inputs.values():
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) < 0:
                raise ModelError(mjcf, f"missing required actuator {a!r}")
        if self.validate is not None:
            self.validate(model, Path(mjcf))
        for sc in self.scenario_list:
            steps_per_period(sc.hold_period, model.opt.timestep, mjcf)
        params = tuple(read_field(model, Path(mjcf), self.parameters[n]) for n in self.model.param_names)
        from .api_inputs import check_observers
        check_observers(self, model, Path(mjcf), params)
        return params

    # -- scenarios and sides --------------------------------------------------------------
    def scenarios(self, params, quick: bool = False):
        return {sc.name: sc for sc in self.scenario_list}

    def initial_state(self, scenario: Scenario) -> np.ndarray:
        names = self.model.state_names
        unknown = set(scenario.initial) - set(names)
        if unknown:
            raise ModelError(None, f"{self.name}/{scenario.name}: initial state names {sorted(unknown)} "
                             f"are not state names ({', '.join(names)})")
        return np.array([float(scenario.initial.get(n, 0.0)) for n in names])

    def wiring(self, scenario: Scenario):
        """How ``scenario``'s law feeds the model's inputs and the twin's actuators, by name
        (:mod:`crossval.api_inputs`); a UsageError naming both lists when they do not match."""
        from .api_inputs import wiring
        return wiring(self.name, self.model.input_names, self.inputs, scenario.law(), scenario.name)

    def sides(self, params, mjcfs, scenario, quick: bool = False):
        self.wiring(scenario)                       # refused here, before any run
        n = scenario.periods
        return [Side("analytic", "analytic", partial(_analytic_side, self.name, params, scenario),
                     n * 1e-3),
                *[Side("mujoco" if i == 0 else f"mujoco_{Path(p).stem}", "mujoco",
                       partial(_mujoco_side, self.name, params, str(p), scenario), n * 1e-3)
                  for i, p in enumerate(mjcfs)]]

    def simulate_reference(self, params, scenario):
        return _analytic(self, params, scenario)

    def simulate_twin(self, params, model, path, scenario):
        return _twin(self, params, model, path, scenario)

    def comparisons(self, params, scenario, runs):
        out = []
        for label in runs:
            if label == "analytic":
                continue
            for obs, tol in self.tolerances.items():
                unit = self.units.get(obs, "")
                metric = f"{obs}_max_abs" + (f"_{unit}" if unit else "")
                out.append(Comparison("analytic", label, metric,
                                      partial(_max_abs, "analytic", label, obs), tol,
                                      scale=partial(_motion, "analytic", obs)))
        return out

    def premises(self, params, scenario, runs):
        return [Comparison("scenario_premise", label, p.metric, partial(_premise, p.measure, label),
                           p.tolerance, premise=True,
                           locate=partial(_premise, p.locate, label) if p.locate else None)
                for label in runs if label != "analytic" for p in self.premise_list]

    def checks(self, params, mjcfs, quick: bool = False):
        return Checks(self.closed_form(self, params) if self.closed_form else [])

    def studies(self, params, mjcfs):
        if self.convergence is None:
            return []
        return [Side("convergence", "study", partial(_study, self.name, params, str(mjcfs[0])), 1.0)]

    def study_records(self, params, results):
        from .core.records import judge
        if "convergence" not in results:
            return []
        points, orders = results["convergence"]
        return [judge(self.name, "convergence", "analytic", f"mujoco_{integ}", "observed_order",
                      order, None, sum(p.wall_s for p in points),
                      note="slope of log(error) vs log(dt); informational")
                for integ, order in orders.items()]

    equations_reference = "analytic"

    def equations(self, params, mjcfs, references):
        from .api_equations import spec
        return spec(self, params, mjcfs, references)

    # -- presentation -----------------------------------------------------------------------
    def figures(self, result, out_dir):
        from .api_report import figures
        return figures(self, result, out_dir)

    def section(self, result):
        from .api_report import section
        return section(self, result)

    def animation(self, result, scenario):
        from .api_report import animation
        return animation(self, result, scenario)


# -- the public API in one place: every name a user imports (docs/api.md) ------------------------
from .core.errors import OutsideAnalyticModel, UsageError  # noqa: E402
from .core.harness import RunResult, run  # noqa: E402
from .core.records import CaseRecord, judge  # noqa: E402
from .core.signals import (DiscretePI, Held, MinimumJerk, OpenLoop, PDTracking,  # noqa: E402
                           RaisedCosinePulse, Ramp, SinePulse, SineSquaredPulse, Step, Zero)
from .core.equations import EquationReport  # noqa: E402
from .systems import register  # noqa: E402
from .testing import assert_agrees, assert_equations_agree, check_conformance  # noqa: E402

__all__ = [
    # models and systems
    "MechanicsModel", "ModelSystem", "Premise", "register", "read_field",
    # scenarios and their input laws (one law feeds both sides under a zero-order hold)
    "Scenario", "OpenLoop", "Held", "DiscretePI", "PDTracking", "Step", "Ramp",
    "RaisedCosinePulse", "SinePulse", "SineSquaredPulse", "Zero", "MinimumJerk",
    # tolerances, records, results
    "Tolerance", "judge", "CaseRecord", "Trajectory", "RunResult", "run", "EquationReport",
    "ConvergenceSpec",
    # errors (exit 2 and 3)
    "ModelError", "OutsideAnalyticModel", "SimulationError", "UsageError",
    # tests
    "assert_agrees", "assert_equations_agree", "check_conformance",
]
