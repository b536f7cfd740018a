"""The equation-level check of one system: sample states, evaluate, split, judge.

:func:`check_equations` asks the system for its :class:`~.spec.EquationSpec`, draws
``states`` seeded random states in the system's box for each analytic model, adds
``along`` states from each scenario's reference run, and for every (model, twin) pair
records each equation's residual and terms (:mod:`.attribution`) and the kinematic checks
(:mod:`.kinematics`).  A deliberately wrong model passes when its defect is named exactly.

The states are evaluated on the processes in runs of consecutive samples (:func:`chunks`),
each run of one family's pairs against one twin sharing MuJoCo's evaluations; each pair is
then judged once from all its runs, so the records do not depend on the number of processes.
Where the system's models do not read the reference runs (``equations_use_references`` is
False), those runs are a job of the same pool, beside the random states' runs, and the states
along them are evaluated by one more run per family and twin once they are done (the same
samples at the same places in each model's list as when run first: the same records).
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
from . import many
from .kinematics import KinematicProbe, KinematicState, kinematic_records, summarise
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
    """One (model, twin)'s states over a run of consecutive samples: the split residuals, the
    constraints' largest velocities over the run (:func:`.kinematics.summarise`), the states
    whose map was checked, and the time they took [s]."""

    parts: Parts
    constraints: dict[str, tuple[float, ...]]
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
    chosen = [samples[n] for n in checked]
    found = kin.state_maps(chosen, candidates)
    forms = many.at_samples(probe, Splitter(model, probe).structured(chosen),
                            np.array([f[3] for f in found], float),
                            4 + len(model.inputs)) if chosen else []
    maps = {n: (f[0], f[1], f[2], m) for n, f, m in zip(checked, found, forms)}
    kstates = [KinematicState(*maps[n]) for n in checked]
    return Evaluated(parts, summarise(constraints), kstates, time.perf_counter() - start)


#: this process's probes, by (model, twin) object identity (each holds its compiled model and
#: data; a forked worker evaluating several runs of a pair builds them once)
_PROBES: dict[tuple[int, int], tuple] = {}
_PROBES_KEPT = 32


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
    constraints = [c.constraints for c in runs]
    records = Attributor(system, model, twin.twin, spec.tolerance, _Naming(model, twin)).dynamics(
        parts, 0.0)
    wall = sum(c.wall_s for c in runs) + time.perf_counter() - start
    records = [replace(r, wall_s=wall) for r in records]
    records += kinematic_records(system, model, twin, constraints, kstates, wall)
    if model.expected is not None:
        records = expected_match(model, records)
    return records


def _evaluate(pairs, samples: dict[str, list[Sample]], lo: int, hi: int) -> list[Evaluated]:
    """One job: samples ``lo:hi`` of each pair of one family and twin (sharing MuJoCo's
    evaluations among them)."""
    return _run(pairs, {model.label: samples[model.label][lo:hi] for model, _ in pairs}, lo)


def _evaluate_along(pairs, offset: int, along: int, refs) -> tuple[dict, list[Evaluated]]:
    """One job: the states along the reference runs ``refs`` of each pair's model (the
    ``offset``-th of its list first), and their evaluation."""
    chosen: dict[str, list[Sample]] = {}
    for model, _ in pairs:
        if model.label not in chosen:
            chosen[model.label] = _along(model, refs, along)
    return chosen, _run(pairs, chosen, offset)


def _run(pairs, chosen: dict[str, list[Sample]], offset: int) -> list[Evaluated]:
    shared = Shared() if len(pairs) > 1 else None
    out = [evaluate_pair(model, twin, chosen[model.label], offset, shared)
           if chosen[model.label] else None for model, twin in pairs]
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
    # the reference runs beside the random states' evaluation, on the pool, where the system's
    # models do not need them (their box is not drawn from them)
    beside = (refs is None and along > 0 and jobs > 1
              and not getattr(system, "equations_use_references", True))
    if refs is None and not beside:
        needed = along > 0 or getattr(system, "equations_use_references", True)
        refs = references(system, params) if needed else {}
    stage("references")
    spec: EquationSpec | None = system.equations(params, list(mjcfs), refs or {})
    if spec is None:
        return None
    stage("models")
    samples = {model.label: _draws(model, seed, states) + ([] if beside else
                                                          _along(model, refs, along))
               for model in spec.models}
    groups: dict[tuple, list] = {}
    for model in spec.models:
        for twin in model.twins:
            groups.setdefault((model.family or model.label, twin.twin), []).append((model, twin))
    groups = list(groups.values())
    stage("sampling")
    work = _work(groups, samples, jobs, (partial(references, system, params), states, along)
                 if beside else None)
    # the objects made so far (the models, the samples) live until the end: the collector need
    # not scan them again at every pass, here or in the forked workers
    gc.freeze()

    def on_done(key, value, seconds):
        if key == REFERENCES:
            stages["references beside"] = seconds
        if progress:
            progress(_progress(groups, key))
    try:
        done = scheduler.raise_failed(scheduler.execute(work, jobs, on_done))
    finally:
        gc.unfreeze()
        _PROBES.clear()            # this process's (one job at a time), not kept past the check
    if beside:
        _take_along(groups, samples, done, states)
    stage("evaluation")
    records: list[EquationRecord] = []
    for g, pairs in enumerate(groups):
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


def _draws(model: EquationModel, seed: int, states: int) -> list[Sample]:
    """The model's random states: one seed for every model, so that models of one mechanism
    that draw from one physical box (the formulations of one robot) see the same states."""
    rng = np.random.default_rng(seed)
    if model.draw_many is None:
        return [model.draw(rng) for _ in range(states)]
    out = list(model.draw_many(rng, states))
    if len(out) != states:
        raise ValueError(f"{model.label}: draw_many gave {len(out)} states, not {states}")
    one = np.random.default_rng(seed)
    for s in out[:DRAW_CHECK]:
        d = model.draw(one)
        if not (s.t == d.t and np.array_equal(s.x, d.x) and np.array_equal(s.tau, d.tau)):
            raise ValueError(f"{model.label}: draw_many does not give draw's states (first "
                             f"{DRAW_CHECK} compared, bit for bit)")
    return out


#: how many of ``draw_many``'s states are compared with ``draw``'s in every check (all of them
#: would cost what ``draw_many`` saves; the bundled ones are compared over 1,000 in the tests)
DRAW_CHECK = 5


#: the key of the reference runs' job, when they run beside the evaluation
REFERENCES = ("references",)


def _work(groups: list, samples: dict, jobs: int, beside) -> list:
    """The jobs: runs of each group's samples; with ``beside = (run_references, states,
    along)`` also the reference runs (first) and, after them, each group's states along them."""
    from .. import scheduler
    work = []
    rank = 1 if beside else 0
    for g, pairs in enumerate(groups):
        count = max(len(samples[model.label]) for model, _ in pairs)
        for lo, hi in chunks(count, len(groups), jobs):
            work.append(scheduler.Job((g, lo), partial(_evaluate, pairs, samples, lo, hi),
                                      float(len(pairs) * (hi - lo)), rank=rank))
    if beside:
        run_references, states, along = beside
        work.append(scheduler.Job(REFERENCES, run_references, 0.0, rank=0))
        for g, pairs in enumerate(groups):
            work.append(scheduler.Job((g, states), partial(_evaluate_along, pairs, states, along),
                                      0.0, (("refs", REFERENCES),), rank=1))
    return work


def _take_along(groups: list, samples: dict, done: dict, offset: int) -> None:
    """The states along the reference runs, drawn in the jobs that evaluated them (keys
    ``(group, offset)``), appended to each model's samples (once per model); those jobs'
    evaluations are left in ``done`` in their place."""
    done.pop(REFERENCES)
    added = set()
    for g, pairs in enumerate(groups):
        chosen, done[(g, offset)] = done[(g, offset)]
        for model, _ in pairs:
            if model.label not in added:
                samples[model.label] = samples[model.label] + chosen[model.label]
                added.add(model.label)


def _progress(groups: list, key) -> str:
    if key == REFERENCES:
        return "reference runs"
    return f"{len(groups[key[0]])} pairs, samples from {key[1]}"
