"""The equation-level check as a job of a report's pool (:func:`crossval.core.harness.run_many`).

The job runs after the plan's reference sides, whose trajectories give it its states along
each scenario (:attr:`crossval.core.contract.System.equations_reference`).
"""
from __future__ import annotations

from functools import partial

from .. import scheduler
from .check import check_equations


def equations_job(i: int, p, rank: int) -> scheduler.Job:
    """The equation-level check of plan ``i``, after the reference sides it takes states from."""
    ref = p.system.equations_reference
    needs = tuple((sc.name, (i, sc.name, ref)) for sc in p.scenarios
                  if any(s.label == ref for s in p.sides[sc.name]))
    return scheduler.Job((i, "__equations__", ""), partial(_check_equations, p), 10.0, needs, rank)


def _check_equations(p, **refs):
    return check_equations(p.system, p.params, p.paths, states=p.equation_states, refs=refs)
