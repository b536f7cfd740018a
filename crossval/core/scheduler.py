"""One pool for many simulations: dependency-aware, longest first, results as they come.

:func:`execute` runs a list of :class:`Job` on ``jobs`` forked processes.  A
job starts as soon as the jobs it needs have finished (not in waves), the
longest ready job first; one pool serves every job of a call, so the cores do
not idle between scenarios, systems or variants.  The jobs themselves are not
pickled: the pool's initializer hands each forked worker the call's job list
(a fork copies it; nothing is pickled), and the workers look jobs up by index
(only the trajectories a job needs, and its result, cross the process
boundary).  The parent's own state is not touched, so calls may nest (a job
that runs an execute of its own) or run from two threads.  Each job is a pure
function of its inputs, so the results are identical for every ``jobs`` (tests
check this).

While the workers simulate, the parent process is free: ``on_done(key, value)``
runs there after each job, so a caller can judge and draw figures of a finished
run while the others are still simulating.
"""
from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Callable, Hashable

#: in a worker: the job list of the pool that forked it (set by :func:`_install`)
_JOBS: list["Job"] = []


@dataclass(frozen=True)
class Job:
    """``fn(**{name: result of need})``; ``needs`` maps keyword names to other jobs' keys.

    Ready jobs start in the order of ``(rank, -cost)``: lower ranks first, and
    within a rank the longest first (``cost`` is a rough run time, s).
    """

    key: Hashable
    fn: Callable[..., Any]
    cost: float = 1.0
    needs: tuple[tuple[str, Hashable], ...] = ()
    rank: int = 0


@dataclass(frozen=True)
class Failed:
    """The exception a job raised, in place of its result."""

    error: BaseException


def _install(table: list["Job"]) -> None:
    """A worker's initializer: the job list its pool runs (inherited through fork, not pickled)."""
    global _JOBS
    _JOBS = table


def _work(index: int, needed: dict, table: list | None = None) -> tuple[Any, float]:
    """Run job ``index`` of ``table`` (default: the list this worker's pool installed)."""
    start = time.perf_counter()
    try:
        value = (_JOBS if table is None else table)[index].fn(**needed)
    except Exception as exc:             # noqa: BLE001 - returned to the caller, who decides
        value = Failed(exc)
    return value, time.perf_counter() - start


def raise_failed(done: dict[Hashable, Any]) -> dict[Hashable, Any]:
    """``done`` itself if no job failed; else raise the first failed job's exception."""
    for value in done.values():
        if isinstance(value, Failed):
            raise value.error
    return done


class Skipped(Exception):
    """A job not started because ``skip(key)`` said so (its run already failed)."""


def execute(jobs_list: list[Job], jobs: int = 1,
            on_done: Callable[[Hashable, Any, float], None] | None = None,
            skip: Callable[[Hashable], bool] | None = None,
            after_fork: Callable[[], None] | None = None) -> dict[Hashable, Any]:
    """Run every job; return ``{key: result}`` (a :class:`Failed` for a job that raised).

    ``on_done(key, result, seconds)`` is called in this process after each job,
    in completion order.  A job whose need failed is not run: its result is
    that need's :class:`Failed`; nor is a job for which ``skip(key)`` is true
    when it would start (``Failed(Skipped())``).  ``after_fork()`` is called once in
    this process as soon as the workers are running (at once without a pool): work
    the parent needs later and the workers do not, such as importing matplotlib,
    done while they simulate.
    """
    keys = [j.key for j in jobs_list]
    if len(set(keys)) != len(keys):
        raise ValueError("job keys must be unique")
    index = {j.key: i for i, j in enumerate(jobs_list)}
    unknown = [(j.key, k) for j in jobs_list for _, k in j.needs if k not in index]
    if unknown:
        raise ValueError(f"jobs with unmet needs: {unknown}")
    done: dict[Hashable, Any] = {}
    pending = sorted(range(len(jobs_list)), key=lambda i: (jobs_list[i].rank, -jobs_list[i].cost))

    def ready(limit=None):
        """Up to ``limit`` pending jobs whose needs are done, in order; failed needs settle at once."""
        out = []
        for i in list(pending):
            if limit is not None and len(out) >= max(limit, 0):
                break
            needs = jobs_list[i].needs
            if all(k in done for _, k in needs):
                pending.remove(i)
                bad = next((done[k] for _, k in needs if isinstance(done[k], Failed)), None)
                if bad is None and skip is not None and skip(jobs_list[i].key):
                    bad = Failed(Skipped(jobs_list[i].key))
                if bad is not None:
                    finish(i, bad, 0.0)
                else:
                    out.append((i, {name: done[k] for name, k in needs}))
        return out

    def finish(i, value, seconds):
        done[jobs_list[i].key] = value
        if on_done:
            on_done(jobs_list[i].key, value, seconds)

    if jobs <= 1 or len(jobs_list) <= 1:
        if after_fork:
            after_fork()
        while pending:
            before = len(pending)
            batch = ready(1)
            if not batch and len(pending) == before:
                raise ValueError("circular needs among jobs")
            for i, needed in batch:
                if skip is not None and skip(jobs_list[i].key):
                    finish(i, Failed(Skipped(jobs_list[i].key)), 0.0)
                else:
                    finish(i, *_work(i, needed, jobs_list))
        return done
    _pool_loop(jobs_list, min(jobs, len(jobs_list)), pending, ready, finish, after_fork)
    return done


def _pool_loop(jobs_list, workers, pending, ready, finish, after_fork) -> None:
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork"),
                             initializer=_install, initargs=(jobs_list,)) as pool:
        running = {}
        while pending or running:
            before = len(pending)
            # one job queued beyond the busy workers, no more: a job made ready by a finished
            # one then starts in its (rank, cost) place, not behind everything submitted
            for i, needed in ready(workers + 1 - len(running)):
                running[pool.submit(_work, i, needed)] = i
            if after_fork:                      # the first submission forked every worker
                after_fork()
                after_fork = None
            if not running:
                if len(pending) == before:
                    raise ValueError("circular needs among jobs")
                continue
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in finished:
                finish(running.pop(f), *f.result())
