"""The equation-level check of one system: sample states, evaluate, split, judge.

:func:`check_equations` asks the system for its :class:`~.spec.EquationSpec`, draws
``states`` seeded random states in the system's box for each analytic model, adds
``along`` states from each scenario's reference run, and for every (model, twin) pair
records each equation's residual and terms (:mod:`.attribution`) and the kinematic checks
(:mod:`.kinematics`).  A deliberately wrong model passes when its defect is named exactly.
"""
from __future__ import annotations

import time
from functools import partial
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import SimulationError
from .attribution import Attributor, expected_match
from .kinematics import KinematicProbe, KinematicState, kinematic_records
from .probe import Shared, TwinProbe
from .records import EquationReport, EquationRecord
from .spec import EquationModel, EquationSpec, Sample
from .stencil import flow_steps
from .structured import Splitter

#: default number of random states per model, and of states along each scenario's reference
STATES = 1000
ALONG = 50
#: the state map's self-consistency (a property of the map, not of the dynamics) is checked at
#: every MAP_EVERY-th state; the constraints at every state
MAP_EVERY = 20
#: the default seed (every draw is seeded; ``--seed`` changes it)
SEED = 20261223


def references(system, params) -> dict[str, Any]:
    """Each scenario's reference run (``system.simulate_reference``), where the system has one."""
    out = {}
    for name, sc in system.scenarios(params).items():
        try:
            out[name] = system.simulate_reference(params, sc)
        except NotImplementedError:
            return {}
    return out


def _along(model: EquationModel, refs: Mapping[str, Any], n: int) -> list[Sample]:
    if model.along is None or n <= 0:
        return []
    out = []
    for ref in refs.values():
        out += model.along(ref, n)
    return out


def check_pair(system: str, spec: EquationSpec, model: EquationModel, twin, samples,
               shared: Shared | None) -> list[EquationRecord]:
    """Records of one model against one twin over ``samples``."""
    start = time.perf_counter()
    probe = TwinProbe(model, twin, shared)
    splitter = Splitter(model, probe)
    kin = KinematicProbe(probe)
    parts = splitter.split(samples)
    bad = ~(np.all(np.isfinite(parts.residual), axis=1) & np.all(np.isfinite(parts.scale), axis=1))
    if np.any(bad):
        s = samples[int(np.argmax(bad))]
        raise SimulationError(twin.path, f"equations of {model.label}: a non-finite residual "
                              f"at t = {s.t:g} s, x = {np.round(s.x, 6).tolist()}")
    kstates = []
    for n, s in enumerate(samples):
        if n % MAP_EVERY == 0:
            J = probe.jacobian(s.t, s.x, s.tau)
            h = float(parts.steps[n])
            steps = (h,) if h else flow_steps(
                float(np.max(np.abs(model.rhs(s.t, s.x, s.tau)), initial=0.0)))
            kstates.append(KinematicState(kin.constraints(s), *kin.state_map(s, J, steps)))
        else:
            kstates.append(KinematicState(kin.constraints(s), {}, 1.0, 0.0))
    wall = time.perf_counter() - start
    records = Attributor(system, model, twin.twin, spec.tolerance, splitter).dynamics(parts, wall)
    records += kinematic_records(system, model, twin, kstates, wall)
    if model.expected is not None:
        records = expected_match(model, records)
    return records


def _group(system: str, spec: EquationSpec, pairs, samples: dict[str, list[Sample]]):
    """The records of one family's pairs against one twin (sharing MuJoCo's evaluations)."""
    shared = Shared() if len(pairs) > 1 else None
    out = []
    for model, twin in pairs:
        out += check_pair(system, spec, model, twin, samples[model.label], shared)
    return out


def check_equations(system, params, mjcfs, *, states: int = STATES, along: int = ALONG,
                    seed: int = SEED, refs: Mapping[str, Any] | None = None, jobs: int = 1,
                    progress: Callable[[str], None] | None = None) -> EquationReport | None:
    """The equation-level check of ``system`` on ``mjcfs`` (None: the system has none).

    Parameters
    ----------
    system : System
    params : the system's parameters (``system.load``)
    mjcfs : sequence of Path
        The twins' MJCF files.
    states : int
        Random states per model (seeded: ``seed``).
    along : int
        States per scenario along the reference run (``refs``, or the system's
        ``simulate_reference`` when not given).
    jobs : int
        Processes (the results are the same for any number).
    progress : callable, optional
        ``progress(label)`` after each group of (model, twin) pairs.
    """
    from .. import scheduler

    start = time.perf_counter()
    if refs is None:
        refs = references(system, params)
    spec: EquationSpec | None = system.equations(params, list(mjcfs), refs)
    if spec is None:
        return None
    samples = {}
    for model in spec.models:
        # one seed for every model: models of one mechanism that draw from one physical box
        # (the formulations of one robot) see the same states
        rng = np.random.default_rng(seed)
        samples[model.label] = [model.draw(rng) for _ in range(states)] + _along(model, refs, along)
    groups: dict[tuple, list] = {}
    for model in spec.models:
        for twin in model.twins:
            groups.setdefault((model.family or model.label, twin.twin), []).append((model, twin))
    work = [scheduler.Job(i, partial(_group, system.name, spec, pairs, samples),
                          float(len(pairs)))
            for i, pairs in enumerate(groups.values())]
    done = scheduler.raise_failed(scheduler.execute(
        work, jobs, (lambda key, value, s: progress(f"{len(groups[list(groups)[key]])} pairs"))
        if progress else None))
    records: list[EquationRecord] = [r for i in range(len(work)) for r in done[i]]
    return EquationReport(system.name, records, states, along, seed, spec.box,
                          time.perf_counter() - start)
