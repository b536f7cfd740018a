"""Cross-validation inside a user's own pytest suite.

>>> from crossval.testing import assert_agrees
>>> assert_agrees("shell_pendulum", scenarios=["open_loop"], quick=True)   # doctest: +SKIP

>>> from crossval.testing import assert_equations_agree
>>> assert_equations_agree("shell_pendulum", states=200)   # doctest: +SKIP

The failure message is the agreement table: every case that fails its
tolerance, with its value, tolerance and reason; a run that leaves the
analytic model's premise fails with the premise named (it is not an
agreement).  The pytest plugin (:mod:`crossval.testing.plugin`, registered
through the ``pytest11`` entry point) adds ``--crossval-variants DIR``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from crossval.core.contract import System
from crossval.core.harness import RunResult, run

from .conformance import check_conformance

__all__ = ["agreement_table", "assert_agrees", "assert_equations_agree", "check_conformance"]


def agreement_table(records) -> str:
    """The records as an aligned text table (value, tolerance, verdict, reason)."""
    rows = [("scenario", "reference", "candidate", "metric", "value", "tolerance", "verdict", "reason")]
    for r in records:
        tol = "-" if r.tolerance is None else ("≥" if r.bound == "min" else "≤") + f"{r.tolerance:.3g}"
        rows.append((r.scenario, r.reference, r.candidate, r.metric, f"{r.value:.3e}", tol,
                     r.verdict.upper() if r.verdict in ("fail", "outside") else r.verdict, r.note))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]) - 1)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[-1]
                     for row in rows)


def assert_agrees(system: System | str, scenarios: Sequence[str] | None = None, *,
                  model: str | Path | Sequence[str | Path] | None = None, quick: bool = False,
                  jobs: int = 1, law=None) -> RunResult:
    """Run the cross-validation and fail with the agreement table unless every case passes.

    Parameters
    ----------
    system : System or str
        A System object or a registered name.
    scenarios : sequence of str, optional
        Default: all of the system's.
    model : path or sequence of paths, optional
        The MJCF file(s); default: the system's bundled ones.
    quick, jobs, law
        As for :func:`crossval.core.harness.run`.

    Returns
    -------
    RunResult
        For further checks of your own.
    """
    from crossval.systems import get_system

    system = get_system(system) if isinstance(system, str) else system
    mjcfs = None if model is None else ([model] if isinstance(model, (str, Path)) else list(model))
    result = run(system, mjcfs, scenarios, quick=quick, jobs=jobs, law=law, checks=False)
    bad = [r for r in result.records if not r.passed]
    if bad:
        outside = [r for r in bad if r.verdict == "outside"]
        head = (f"{system.name}: the run left the analytic model's premise "
                f"({len(outside)} premise(s)); " if outside else f"{system.name}: ")
        raise AssertionError(head + f"{len(bad)} of {len(result.records)} cases fail\n"
                             + agreement_table(bad))
    return result


def assert_equations_agree(system: System | str, model: str | Path | Sequence[str | Path] | None = None,
                           *, states: int = 1000, along: int = 50, seed: int | None = None,
                           jobs: int = 1):
    """Check every analytic model's equations of motion against MuJoCo's (the equation-level
    check, :func:`crossval.core.equations.check_equations`) and fail with its table unless every
    correct model agrees and every deliberately wrong one has its defect named.

    Parameters
    ----------
    system : System or str
    model : path or sequence of paths, optional
        The MJCF file(s); default: the system's bundled ones.
    states : int
        Seeded random states per model.
    along : int
        States along each scenario's reference run.
    seed : int, optional
        Default: the check's own seed.
    jobs : int
        Processes (the results are the same for any number).

    Returns
    -------
    EquationReport
    """
    from crossval.core.equations import SEED, check_equations
    from crossval.core.equations.render import closing, table
    from crossval.core.harness import load
    from crossval.systems import get_system

    system = get_system(system) if isinstance(system, str) else system
    mjcfs = None if model is None else ([model] if isinstance(model, (str, Path)) else list(model))
    paths, params = load(system, mjcfs)
    report = check_equations(system, params, paths, states=states, along=along,
                             seed=SEED if seed is None else seed, jobs=jobs)
    if report is None:
        raise AssertionError(f"{system.name} has no equation-level check")
    if not report.passed:
        from dataclasses import replace
        bad = replace(report, records=[r for r in report.records if not r.passed])
        raise AssertionError(closing(report) + "\n" + table(bad))
    return report
