"""The one pool (crossval.core.scheduler) and run_many, on synthetic jobs with known answers."""
from __future__ import annotations

import os
from functools import partial

import numpy as np
import pytest

from crossval.core import scheduler
from crossval.core.scheduler import Failed, Job, Skipped, execute

ORDER: list = []


def _value(x, **needed):
    ORDER.append(x)
    return x + sum(needed.values())


def _boom(**needed):
    raise RuntimeError("boom")


def _pid(**needed):
    return os.getpid()


def test_serial_order_is_rank_then_longest_first_after_needs():
    ORDER.clear()
    jobs = [Job("short", partial(_value, 1), cost=1.0),
            Job("long", partial(_value, 2), cost=5.0),
            Job("late", partial(_value, 3), cost=9.0, rank=1),
            Job("child", partial(_value, 4), cost=100.0, needs=(("a", "short"),))]
    out = execute(jobs, 1)
    assert ORDER == [2, 1, 4, 3]          # long, short, then child (its need done), rank 1 last
    assert out == {"short": 1, "long": 2, "late": 3, "child": 5}


def test_parallel_results_equal_serial_and_needs_are_passed():
    jobs = [Job(i, partial(_value, float(i)), cost=float(i % 3)) for i in range(6)]
    jobs.append(Job("sum", partial(_value, 0.5), needs=(("a", 4), ("b", 5))))
    assert execute(jobs, 2) == execute(jobs, 1)
    assert execute(jobs, 2)["sum"] == 9.5


def test_jobs_are_not_pickled_only_their_results():
    """The workers get the job list through fork: a job may be a closure (a user's model)."""
    jobs = [Job(i, (lambda i=i, **needed: 10 * i)) for i in range(4)]
    assert execute(jobs, 2) == {i: 10 * i for i in range(4)}


def test_parallel_runs_in_other_processes_and_reports_in_the_parent():
    seen = []
    out = execute([Job(i, _pid) for i in range(4)], 2, on_done=lambda k, v, s: seen.append(os.getpid()))
    assert os.getpid() not in out.values()
    assert seen == [os.getpid()] * 4


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_failure_is_returned_and_its_dependents_not_run(jobs):
    ORDER.clear()
    out = execute([Job("bad", _boom, cost=2.0), Job("ok", partial(_value, 7)),
                   Job("child", partial(_value, 1), needs=(("x", "bad"),))], jobs)
    assert isinstance(out["bad"], Failed) and str(out["bad"].error) == "boom"
    assert out["child"] is out["bad"]
    assert out["ok"] == 7
    if jobs == 1:
        assert 1 not in ORDER


def test_skip_stops_jobs_not_yet_started():
    out = execute([Job("a", partial(_value, 1), cost=2.0), Job("b", partial(_value, 2))], 1,
                  skip=lambda key: key == "b")
    assert out["a"] == 1 and isinstance(out["b"].error, Skipped)


def test_bad_job_lists_are_refused():
    with pytest.raises(ValueError, match="unique"):
        execute([Job("a", _pid), Job("a", _pid)])
    with pytest.raises(ValueError, match="unmet needs"):
        execute([Job("a", _pid, needs=(("x", "missing"),))])
    with pytest.raises(ValueError, match="circular"):
        execute([Job("a", _pid, needs=(("x", "b"),)), Job("b", _pid, needs=(("x", "a"),))])


def test_run_many_equals_separate_runs_and_reports_each_plan_once():
    from crossval.core.harness import plan, run, run_many
    from crossval.systems import get_system

    system = get_system("shell_pendulum")
    plans = [plan(system, scenarios=["open_loop"], quick=True) for _ in range(2)]
    done = []
    many = run_many(plans, 2, on_result=lambda i, r: done.append(i))
    alone = run(system, scenarios=["open_loop"], quick=True)
    assert sorted(done) == [0, 1]
    for result in many:
        assert [(r.candidate, r.metric, r.value) for r in result.records] == \
               [(r.candidate, r.metric, r.value) for r in alone.records]
        traj = result.scenarios["open_loop"].runs["mujoco_planar"]
        assert np.array_equal(traj["ball_position"],
                              alone.scenarios["open_loop"].runs["mujoco_planar"]["ball_position"])


def test_run_many_gives_a_failed_plan_its_exception_and_completes_the_others(tmp_path):
    from crossval.core.contract import Side
    from crossval.core.harness import plan, run_many
    from crossval.systems import get_system

    system = get_system("shell_pendulum")
    good = plan(system, scenarios=["open_loop"], quick=True)
    bad = plan(system, scenarios=["open_loop"], quick=True)
    bad.sides["open_loop"].append(Side("broken", "mujoco", _boom, 99.0))
    results = run_many([bad, good], 2)
    assert isinstance(results[0], RuntimeError)
    assert results[1].records and all(r.passed for r in results[1].records)


def _nested(x, **needed):
    """A job that runs a pool-less execute of its own (a sweep variant's harness run does)."""
    inner = execute([Job("a", partial(_value, x)), Job("b", partial(_value, 2 * x))], 1)
    return inner["a"] + inner["b"]


@pytest.mark.parametrize("jobs", [1, 2])
def test_nested_execute_in_a_job_leaves_the_outer_table_alone(jobs):
    out = execute([Job(i, partial(_nested, float(i))) for i in range(6)], jobs)
    assert out == {i: 3.0 * i for i in range(6)}
    assert scheduler._JOBS == []           # the parent's table is never set: workers get their own


def test_run_many_reraises_what_on_result_raised():
    """on_result runs on the finisher thread with a pool; its exception reaches the caller."""
    from crossval.core.harness import plan, run_many
    from crossval.systems import get_system

    system = get_system("shell_pendulum")
    plans = [plan(system, scenarios=["open_loop"], quick=True) for _ in range(2)]
    seen = []

    def on_result(i, result):
        seen.append(i)
        raise ValueError(f"figure {i} broke")
    with pytest.raises(ValueError, match="figure . broke"):
        run_many(plans, 2, on_result=on_result)
    assert len(seen) == 1                 # after the first failure the rest is not drawn
