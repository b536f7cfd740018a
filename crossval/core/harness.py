"""The harness core: run a system's scenarios, compare, judge — once, for every system.

:func:`run` is the one verb: it loads and validates the MJCF files, asks the
system for its scenarios and sides, runs every side (on ``jobs`` processes,
longest first, results identical to a serial run), judges the comparisons
and premises into :class:`~crossval.core.records.CaseRecord`, and adds the
system's scenario-independent checks and studies.
"""
from __future__ import annotations

import time
from functools import partial
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

from .contract import Checks, Comparison, Scenario, Side, System
from .errors import SimulationError, UsageError
from . import scheduler
from .records import CaseRecord, judge
from .finisher import Finisher
from .trajectory import Trajectory


@dataclass
class ScenarioResult:
    """One scenario's runs and judged records."""

    scenario: Scenario
    runs: dict[str, Trajectory]
    records: list[CaseRecord]

    @property
    def wall_s(self) -> float:
        return sum(t.wall_s for t in self.runs.values() if isinstance(t, Trajectory))


@dataclass
class RunResult:
    """Everything :func:`run` produced for one system and one set of MJCF files."""

    system: System
    mjcfs: list[Path]
    params: Any
    scenarios: dict[str, ScenarioResult]
    checks: Checks = field(default_factory=Checks)
    studies: dict[str, Any] = field(default_factory=dict)
    study_records: list[CaseRecord] = field(default_factory=list)
    #: the equation-level check (:mod:`crossval.core.equations`), when the plan asked for it
    equations: Any = None
    #: seconds: the elapsed time of :func:`run`; from :func:`run_many`, where runs share
    #: one pool, the sum of this run's own simulations' and checks' times
    wall_s: float = 0.0
    jobs: int = 1

    @property
    def records(self) -> list[CaseRecord]:
        """Checks first, then the equation-level check's, every scenario's records, the studies'."""
        out = list(self.checks.records)
        if self.equations is not None:
            out += self.equations.cases()
        for res in self.scenarios.values():
            out += res.records
        return out + list(self.study_records)

    @property
    def outside(self) -> list[CaseRecord]:
        """Premise records that failed: the run left the analytic model's assumptions."""
        return [r for r in self.records if r.verdict == "outside"]


def load(system: System, mjcfs: Sequence[str | Path] | None = None) -> tuple[list[Path], Any]:
    """Validate the MJCF files (default: the system's bundled ones) and return their parameters."""
    paths = [Path(p) for p in (mjcfs or system.model_paths())]
    loaded = [(p, system.load(p)) for p in paths]
    return paths, system.combine(loaded)


def select(system: System, params: Any, names: Sequence[str] | None, quick: bool) -> list[Scenario]:
    """The named scenarios (default: all); an unknown name is a UsageError listing the choices."""
    available = system.scenarios(params, quick)
    if not names:
        return list(available.values())
    unknown = [n for n in names if n not in available]
    if unknown:
        raise UsageError(f"system {system.name} has no scenario {unknown[0]!r} "
                         f"(choose from {', '.join(available)})")
    return [available[n] for n in dict.fromkeys(names)]


def execute(tasks: list[tuple[str, Side]], jobs: int,
            progress: Callable[[str], None] | None) -> dict[tuple[str, str], Any]:
    """Run sides (a side after those it needs, longest first) on one pool; ``{(group, label): result}``."""
    out = scheduler.raise_failed(scheduler.execute(
        _jobs(0, tasks), jobs, (lambda key, value, s: progress(key[2])) if progress else None))
    return {(g, label): v for (_, g, label), v in out.items()}


def _jobs(index: int, tasks: list[tuple[str, Side]], rank: int = 0) -> list[scheduler.Job]:
    return [scheduler.Job((index, g, s.label), partial(_call_side, s), s.cost,
                          tuple((n, (index, g, n)) for n in s.needs), rank) for g, s in tasks]


def _call_side(side: Side, **needed):
    """Run a side with MuJoCo's own warning print caught: a warning is one line of the error.

    A twin checks MuJoCo's warning counters (:func:`crossval.core.mjcf.check_data`) and
    names the warning in its error; the multi-line text MuJoCo would print is not shown.
    A side that returns although MuJoCo warned is an error too.
    """
    import mujoco

    from .modelfile import one_line
    from .budget import side_clock
    warned: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warned.append)
    try:
        with side_clock(side.label):              # --side-timeout: a side that never returns
            result = side.run(**needed)
    finally:
        mujoco.set_mju_user_warning(previous)
    if warned:
        raise SimulationError(None, f"{side.label}: MuJoCo warned: {one_line(warned[0])}")
    return result


def _blamed(run, blame, **needed):
    """``run``, a twin under a user's input: its instability is reported as the input's."""
    try:
        return run(**needed)
    except SimulationError as exc:
        raise blame(exc) from None


def judge_all(system: System, scenario: str, comparisons: list[Comparison],
              runs: dict[str, Trajectory]) -> list[CaseRecord]:
    """Measure and judge each comparison."""
    out = []
    for c in comparisons:
        value = c.measure(runs)
        wall = c.wall_s if c.wall_s is not None else (
            runs[c.candidate].wall_s if c.candidate in runs else 0.0)
        rec = judge(system.name, scenario, c.reference, c.candidate, c.metric, value,
                    c.tolerance, wall, premise=c.premise)
        if rec.verdict == "outside" and c.locate is not None:
            rec = replace(rec, note=f"{rec.note}; left at {c.locate(runs)}")
        out.append(_against_scale(rec, c, runs))
    return out


def _against_scale(rec: CaseRecord, c: Comparison, runs) -> CaseRecord:
    """A ``"max"`` record whose tolerance is not below the quantity it bounds fails, saying so:
    no result could exceed it (a position figure divided by a tiny radius, an estimate that
    blew up)."""
    if c.scale is None or rec.bound != "max" or rec.tolerance is None:
        return rec
    scale = float(c.scale(runs))
    if rec.tolerance < scale:
        return rec
    return replace(rec, passed=False, note=f"{rec.note}; the tolerance {rec.tolerance:.3g} is not "
                   f"below the quantity it bounds ({scale:.3g}): a candidate that did nothing "
                   "would pass, so it cannot")


@dataclass
class Plan:
    """What :func:`run` will do for one system and one set of MJCF files (nothing run yet)."""

    system: System
    paths: list[Path]
    params: Any
    scenarios: list[Scenario]
    sides: dict[str, list[Side]]
    studies: list[Side]
    quick: bool
    checks: bool
    #: run the equation-level check too (with ``equation_states`` random states per model)
    equations: bool = False
    equation_states: int = 1000

    @property
    def tasks(self) -> list[tuple[str, Side]]:
        return ([(name, side) for name, sides in self.sides.items() for side in sides]
                + [("__study__", s) for s in self.studies])


def plan(system: System, mjcfs: Sequence[str | Path] | None = None,
         scenarios: Sequence[str] | None = None, *, quick: bool = False, checks: bool = True,
         studies: bool = False, law: Callable[[Scenario], Scenario] | None = None,
         equations: bool = False, equation_states: int = 1000) -> Plan:
    """Load and validate the files, choose the scenarios and list every side (see :func:`run`);
    ``equations``: the equation-level check as well, on the scenarios' reference runs."""
    paths, params = load(system, mjcfs)
    chosen = select(system, params, scenarios, quick)
    if law is not None:
        chosen = [law(sc) for sc in chosen]
    check_budget(system, paths, chosen)
    sides = {sc.name: system.sides(params, paths, sc, quick) for sc in chosen}
    blame = getattr(law, "blame", None)          # a user's input file: its values are at fault
    if blame is not None:
        sides = {name: [replace(s, run=partial(_blamed, s.run, blame)) if s.kind == "mujoco" else s
                        for s in group] for name, group in sides.items()}
    study_sides = system.studies(params, paths) if studies else []
    return Plan(system, paths, params, chosen, sides, study_sides, quick, checks, equations,
                equation_states)


def check_budget(system: System, paths: Sequence[Path], scenarios: Sequence[Scenario]) -> None:
    """Refuse, before any simulation, a scenario whose twin needs more steps than the budget
    (:func:`crossval.core.budget.check_steps`, ``--max-steps``)."""
    from .budget import check_steps
    from .errors import ModelError
    from .mjcf import load_model
    for path in paths:
        try:
            timestep = load_model(path).opt.timestep
        except ModelError:          # not an MJCF MuJoCo compiles (a test's stand-in): periods only
            timestep = None
        for sc in scenarios:
            check_steps(system.name, sc, timestep, path)


def finish(p: Plan, done: dict[tuple[str, str], Any], checks: Checks | None = None,
           jobs: int = 1) -> RunResult:
    """Judge a plan's finished sides into a :class:`RunResult` (``checks`` if already run)."""
    system, params = p.system, p.params
    results = {}
    for sc in p.scenarios:
        runs = {}
        for side in p.sides[sc.name]:          # in the order the system lists its sides
            r = done[(sc.name, side.label)]
            runs[side.label] = replace(r, label=side.label) if r.label != side.label else r
        records = judge_all(system, sc.name, system.premises(params, sc, runs), runs)
        records += judge_all(system, sc.name, system.comparisons(params, sc, runs), runs)
        results[sc.name] = ScenarioResult(sc, runs, records)
    study_results = {label: r for (g, label), r in done.items() if g == "__study__"}
    equations = done.get(("__equations__", ""))
    result = RunResult(system, p.paths, params, results, jobs=jobs, studies=study_results)
    if p.checks:
        result.checks = checks if checks is not None else system.checks(params, p.paths, p.quick)
    result.equations = equations
    if study_results:
        result.study_records = system.study_records(params, study_results)
    return result


def run(system: System, mjcfs: Sequence[str | Path] | None = None,
        scenarios: Sequence[str] | None = None, *, quick: bool = False, jobs: int = 1,
        checks: bool = True, studies: bool = False, law: Callable[[Scenario], Scenario] | None = None,
        progress: Callable[[str], None] | None = None) -> RunResult:
    """Cross-validate ``system`` on its MJCF files: the one verb for every system.

    Parameters
    ----------
    system : System
    mjcfs : sequence of paths, optional
        MJCF files run together (default: the system's bundled models).
    scenarios : sequence of str, optional
        Scenario names (default: all of the system's).
    quick : bool
        The variant/sweep mode: fewer analytic sides, same thresholds.
    jobs : int
        Processes; results are identical for every value.
    checks, studies : bool
        Add the scenario-independent checks and the long studies.
    law : callable, optional
        ``law(scenario) -> scenario`` replaces a scenario's input (a user's input file).
    progress : callable, optional
        ``progress(label)`` after each simulation.
    """
    if jobs < 1:
        raise UsageError(f"--jobs must be at least 1, not {jobs}")
    start = time.perf_counter()
    p = plan(system, mjcfs, scenarios, quick=quick, checks=checks, studies=studies, law=law)
    (result,) = run_many([p], jobs, progress=progress)
    if isinstance(result, BaseException):
        raise result
    result.wall_s = time.perf_counter() - start
    return result


def run_many(plans: Sequence[Plan], jobs: int = 1,
             on_result: Callable[[int, RunResult | BaseException], None] | None = None,
             progress: Callable[[str], None] | None = None,
             ranks: Sequence[int] | None = None,
             after_fork: Callable[[], None] | None = None) -> list[RunResult | BaseException]:
    """Run several plans on one pool; a run's checks run in the pool too.

    ``on_result(i, result)`` is called in this process as soon as plan ``i``
    is complete, while the others are still simulating (judge, draw, write): on a
    background thread when there is a pool, except for the plan that completes
    last, which is finished on the calling thread once the pool and that thread
    are gone (so its ``on_result`` may start processes of its own).
    ``ranks[i]`` orders the plans' simulations (lower first; longest first
    within a rank): rank the plans whose results are wanted early lower.
    ``after_fork()`` runs here once the workers are running (see
    :func:`crossval.core.scheduler.execute`).
    A plan one of whose simulations raised gets that exception as its result;
    the others complete.  ``wall_s`` of each result is the sum of its
    simulations' and checks' own run times (the pool is shared).
    """
    if jobs < 1:
        raise UsageError(f"--jobs must be at least 1, not {jobs}")
    jobs_list, left = [], {}
    for i, p in enumerate(plans):
        p.system.prepare(p.params, [s for _, s in p.tasks])
        rank = ranks[i] if ranks is not None else 0
        mine = _jobs(i, p.tasks, rank)
        if p.checks:
            mine.append(scheduler.Job((i, "__checks__", ""), partial(
                p.system.checks, p.params, p.paths, p.quick), 1.0, rank=rank))
        if p.equations:
            from .equations.planned import equations_job
            mine.append(equations_job(i, p, rank))
        jobs_list += mine
        left[i] = len(mine)
    seconds = dict.fromkeys(range(len(plans)), 0.0)
    results: list = [None] * len(plans)
    collected: dict[int, dict] = {i: {} for i in range(len(plans))}

    def complete(i, done):
        results[i] = _complete(plans[i], done, seconds[i], jobs)
        if on_result:
            on_result(i, results[i])

    # judging and on_result (figures) run beside the scheduler's loop when there is a pool,
    # so that the workers are kept busy meanwhile; the plan that completes last is finished
    # here after the pool, when this process is single-threaded again (on_result may fork)
    finisher = Finisher(complete) if jobs > 1 else None
    last: list[int] = []

    def done_one(key, value, s):
        i, group, label = key
        if isinstance(value, scheduler.Failed) and i not in failed:
            failed[i] = value
        collected[i][(group, label)] = value
        seconds[i] += s
        left[i] -= 1
        if progress and group != "__checks__":
            progress(label)
        if left[i] == 0:
            if finisher is None:
                complete(i, collected.pop(i))
            elif any(left.values()):
                finisher.put(i, collected.pop(i))
            else:
                last.append(i)

    failed: dict[int, scheduler.Failed] = {}
    try:
        scheduler.execute(jobs_list, jobs, done_one, skip=lambda key: key[0] in failed,
                          after_fork=after_fork)
    except BaseException:
        if finisher:                # an interrupt: drop what is queued, do not mask the error
            finisher.close(cancel=True)
        raise
    if finisher:
        finisher.close()
    for i in last:
        complete(i, collected.pop(i))
    return results


def _complete(p: Plan, done: dict, seconds: float, jobs: int) -> RunResult | BaseException:
    bad = next((v.error for v in done.values() if isinstance(v, scheduler.Failed)
                and not isinstance(v.error, scheduler.Skipped)), None)
    if bad is not None:
        return bad
    start = time.perf_counter()
    checks = done.pop(("__checks__", ""), None)
    result = finish(p, done, checks, jobs)
    result.wall_s = seconds + time.perf_counter() - start
    return result
