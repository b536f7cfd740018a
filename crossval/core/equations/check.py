"""The equation-level check of one system: sample states, evaluate, split, judge.

:func:`check_equations` asks the system for its :class:`~.spec.EquationSpec`, draws
``states`` seeded random states in the system's box for each analytic model, adds
``along`` states from each scenario's reference run, and for every (model, twin) pair
records each equation's residual and terms (:mod:`.attribution`) and the kinematic checks
(:mod:`.kinematics`).  A deliberately wrong model passes when its defect is named exactly.

The states are evaluated on the processes in runs of consecutive samples (:func:`chunks`),
each run of one family's pairs against one twin sharing MuJoCo's evaluations; each pair is
then judged once from all its runs, so the records do not depend on the number of processes.
"""
from __future__ import annotations

import gc
import time
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import SimulationError
from .attribution import Attributor, expected_match
from .kinematics import KinematicProbe, KinematicState, kinematic_records
from .mapped import Shared
from .probe import TwinProbe
from .records import EquationReport, EquationRecord
from .spec import EquationModel, EquationSpec, Sample
from .stencil import flow_steps
from .structured import Parts, Splitter, concatenate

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


@dataclass
class Evaluated:
    """One (model, twin)'s states over a run of consecutive samples: the split residuals and
    the kinematic states, and the time they took [s]."""

    parts: Parts
    kinematic: list[KinematicState]
    wall_s: float


def evaluate_pair(model: EquationModel, twin, samples: list[Sample], offset: int,
                  shared: Shared | None) -> Evaluated:
    """The states of ``samples`` (the ``offset``-th sample of the model's list first)."""
    start = time.perf_counter()
    probe = _probe(model, twin, shared)
    parts, mapped = Splitter(model, probe).split_mapped(samples)
    bad = ~(np.all(np.isfinite(parts.residual), axis=1) & np.all(np.isfinite(parts.scale), axis=1))
    if np.any(bad):
        s = samples[int(np.argmax(bad))]
        raise SimulationError(twin.path, f"equations of {model.label}: a non-finite residual "
                              f"at t = {s.t:g} s, x = {np.round(s.x, 6).tolist()}")
    if probe.kinematic is None:
        probe.kinematic = KinematicProbe(probe)
    kin = probe.kinematic
    constraints = kin.constraints(mapped)
    checked = [n for n in range(len(samples)) if (offset + n) % MAP_EVERY == 0]
    candidates = []
    for n in checked:
        s, h = samples[n], float(parts.steps[n])
        candidates.append((h,) if h else flow_steps(
            float(np.max(np.abs(model.rhs(s.t, s.x, s.tau)), initial=0.0))))
    maps = dict(zip(checked, kin.state_maps([samples[n] for n in checked], candidates)))
    kstates = [KinematicState(c, *maps.get(n, ({}, 1.0, 0.0))) for n, c in enumerate(constraints)]
    return Evaluated(parts, kstates, time.perf_counter() - start)


#: this process's probes, by (model, twin) object identity (each holds its compiled model and
#: data; a forked worker evaluating several runs of a pair builds them once)
_PROBES: dict[tuple[int, int], tuple] = {}
_PROBES_KEPT = 64


def _probe(model: EquationModel, twin, shared: Shared | None) -> TwinProbe:
    key = (id(model), id(twin))
    hit = _PROBES.get(key)
    if hit is not None and hit[0] is model and hit[1] is twin:
        probe = hit[2]
    else:
        if len(_PROBES) >= _PROBES_KEPT:
            _PROBES.pop(next(iter(_PROBES)))
        probe = TwinProbe(model, twin)
        _PROBES[key] = (model, twin, probe)       # the objects kept: their ids stay theirs
    probe.shared = shared
    return probe


class _Naming:
    """The splitter the attribution asks for a flagged term's speeds (``per_speed``), made on
    first use: the states themselves were evaluated in the workers."""

    def __init__(self, model: EquationModel, twin):
        self.model, self.twin, self._splitter = model, twin, None

    def per_speed(self, sample: Sample, step: float):
        if self._splitter is None:
            self._splitter = Splitter(self.model, TwinProbe(self.model, self.twin))
        return self._splitter.per_speed(sample, step)


def judge_pair(system: str, spec: EquationSpec, model: EquationModel, twin,
               runs: list[Evaluated]) -> list[EquationRecord]:
    """The records of one model against one twin from its evaluated runs of samples, in order."""
    start = time.perf_counter()
    parts = concatenate([c.parts for c in runs])
    kstates = [k for c in runs for k in c.kinematic]
    records = Attributor(system, model, twin.twin, spec.tolerance, _Naming(model, twin)).dynamics(
        parts, 0.0)
    wall = sum(c.wall_s for c in runs) + time.perf_counter() - start
    records = [replace(r, wall_s=wall) for r in records]
    records += kinematic_records(system, model, twin, kstates, wall)
    if model.expected is not None:
        records = expected_match(model, records)
    return records


def _evaluate(pairs, samples: dict[str, list[Sample]], lo: int, hi: int) -> list[Evaluated]:
    """One job: samples ``lo:hi`` of each pair of one family and twin (sharing MuJoCo's
    evaluations among them)."""
    shared = Shared() if len(pairs) > 1 else None
    out = [evaluate_pair(model, twin, samples[model.label][lo:hi], lo, shared)
           if samples[model.label][lo:hi] else None for model, twin in pairs]
    for ev in out:           # the caller has the samples: not sent back (pickling them is slow)
        if ev is not None:
            ev.parts = replace(ev.parts, samples=None)
    return out


def chunks(count: int, groups: int, jobs: int, smallest: int = 100) -> list[tuple[int, int]]:
    """Consecutive runs ``[lo, hi)`` of ``count`` samples for one group: enough runs over all
    ``groups`` for ``jobs`` processes to share the work evenly (two per process), none shorter
    than ``smallest`` samples; one run with one process."""
    if jobs <= 1 or count <= 0:
        return [(0, count)]
    n = max(1, min(-(-2 * jobs // groups), count // smallest))
    edges = np.linspace(0, count, n + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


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

    if states < 1 or along < 0:
        raise ValueError(f"states must be at least 1 and along at least 0, not {states}, {along}")
    start = time.perf_counter()
    stages, mark = {}, [start]

    def stage(name):
        now = time.perf_counter()
        stages[name] = now - mark[0]
        mark[0] = now
    if refs is None:
        refs = references(system, params)
    stage("references")
    spec: EquationSpec | None = system.equations(params, list(mjcfs), refs)
    if spec is None:
        return None
    stage("models")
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
    stage("sampling")
    work = []
    for g, pairs in enumerate(groups.values()):
        count = max(len(samples[model.label]) for model, _ in pairs)
        for lo, hi in chunks(count, len(groups), jobs):
            work.append(scheduler.Job((g, lo), partial(_evaluate, pairs, samples, lo, hi),
                                      float(len(pairs) * (hi - lo))))
    sizes = [len(pairs) for pairs in groups.values()]
    # the objects made so far (the models, the samples) live until the end: the collector need
    # not scan them again at every pass, here or in the forked workers
    gc.freeze()
    try:
        done = scheduler.raise_failed(scheduler.execute(
            work, jobs, (lambda key, value, s: progress(
                f"{sizes[key[0]]} pairs, samples from {key[1]}")) if progress else None))
    finally:
        gc.unfreeze()
    stage("evaluation")
    records: list[EquationRecord] = []
    for g, pairs in enumerate(groups.values()):
        runs = sorted(key for key in done if key[0] == g)
        for p, (model, twin) in enumerate(pairs):
            evaluated = []
            for key in runs:
                ev = done[key][p]
                if ev is not None:
                    lo = key[1]
                    ev.parts.samples = samples[model.label][lo:lo + len(ev.parts.residual)]
                    evaluated.append(ev)
            records += judge_pair(system.name, spec, model, twin, evaluated)
    stage("judging")
    return EquationReport(system.name, records, states, along, seed, spec.box,
                          time.perf_counter() - start, stages_s=stages)
