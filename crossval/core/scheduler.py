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

import contextlib
import multiprocessing as mp
import os
import signal
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Callable, Hashable

from .atomic import WORKER_CLOSES, _signals_deferred
from .errors import WorkerDied
from .interrupts import SIGNALS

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


def _install(table: list["Job"], parent: int, close: tuple[int, ...]) -> None:
    """A worker's initializer: the job list its pool runs (inherited through fork, not pickled).

    The worker ignores SIGINT, SIGTERM and SIGHUP (its parent decides, and stops it: a
    Ctrl-C prints no worker traceback), closes the descriptors listed in ``close`` (a
    folder's lock, which it must not hold), and dies with its parent
    (:func:`die_with_parent`).
    """
    global _JOBS
    _JOBS = table
    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
    for fd in close:
        with contextlib.suppress(OSError):
            os.close(fd)
    die_with_parent(parent)


_PR_SET_PDEATHSIG = 1          # <linux/prctl.h>


def die_with_parent(parent: int) -> None:
    """End this forked process when its parent ends, however it ends (``kill -9`` included).

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)``, the kernel's own parent-death signal
    (sent when the thread that forked ends: pools are made and used on one thread).
    Elsewhere, or if prctl fails: a daemon thread that checks the parent every 0.2 s.
    A parent gone before the request took effect ends the process at once.
    """
    import sys
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if not armed:
        import threading

        def watch():
            while os.getppid() == parent:
                time.sleep(0.2)
            os._exit(1)
        threading.Thread(target=watch, name="crossval-parent-watch", daemon=True).start()
    if os.getppid() != parent:
        os._exit(1)


def _work(index: int, needed: dict, table: list | None = None) -> tuple[Any, float]:
    """Run job ``index`` of ``table`` (default: the list this worker's pool installed)."""
    start = time.perf_counter()
    try:
        value = (_JOBS if table is None else table)[index].fn(**needed)
    except Exception as exc:             # noqa: BLE001 - returned to the caller, who decides
        from .usercode import blame      # here, where the frames are: the user's or the tool's
        value = Failed(blame(exc))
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
    """Run the pending jobs on pools of ``workers`` forked processes.

    A worker that dies (the out-of-memory killer, a segfault, ``kill -9``) breaks its
    pool: the jobs that were in it are then run again one at a time, each on a pool of
    its own, so that the one that kills its worker gets a :class:`Failed` of
    :class:`~crossval.core.errors.WorkerDied` saying how, and the others their results;
    then a new pool goes on with the rest. An exception here (an interrupt) kills the
    workers at once, instead of waiting for their jobs.
    """
    while pending:
        suspects = _one_pool(jobs_list, workers, pending, ready, finish, after_fork)
        after_fork = None
        for i, needed in suspects:
            finish(i, *_alone(jobs_list, i, needed))


def _new_pool(jobs_list, workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork"),
                               initializer=_install,
                               initargs=(jobs_list, os.getpid(), tuple(WORKER_CLOSES)))


def _submit(pool, forked: bool, i: int, needed: dict):
    if forked:
        return pool.submit(_work, i, needed)
    with _signals_deferred():          # the first submission forks: a signal acts after it
        return pool.submit(_work, i, needed)


def _kill(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: its workers killed, its queue dropped."""
    processes = getattr(pool, "_processes", None) or {}
    for p in list(processes.values()):
        with contextlib.suppress(Exception):
            p.kill()
    pool.shutdown(wait=True, cancel_futures=True)


def _one_pool(jobs_list, workers, pending, ready, finish, after_fork) -> list:
    """Run jobs on one pool until none is left or a worker dies; return the jobs it held then."""
    pool = _new_pool(jobs_list, workers)
    running: dict = {}
    forked = False
    try:
        while pending or running:
            before = len(pending)
            # one job queued beyond the busy workers, no more: a job made ready by a finished
            # one then starts in its (rank, cost) place, not behind everything submitted
            for k, (i, needed) in enumerate(batch := ready(workers + 1 - len(running))):
                try:
                    running[_submit(pool, forked, i, needed)] = (i, needed)
                except BrokenProcessPool:       # a worker died since the last wait
                    _kill(pool)
                    return batch[k:] + list(running.values())
                forked = True
                if after_fork:                  # the first submission forked every worker
                    after_fork()
                    after_fork = None
            if not running:
                if len(pending) == before:
                    raise ValueError("circular needs among jobs")
                continue
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            broken = []
            for f in finished:
                i, needed = running.pop(f)
                try:
                    value = f.result()
                except BrokenProcessPool:
                    broken.append((i, needed))
                    continue
                finish(i, *value)
            if broken:
                _kill(pool)
                return broken + list(running.values())
    except BaseException:
        _kill(pool)
        raise
    pool.shutdown(wait=True)
    return []


def _alone(jobs_list, i: int, needed: dict) -> tuple[Any, float]:
    """Job ``i`` on a pool of its own: its result, or a WorkerDied if it kills its worker."""
    pool = _new_pool(jobs_list, 1)
    try:
        future = _submit(pool, False, i, needed)
        procs = list(pool._processes.values())
        try:
            value = future.result()
        except BrokenProcessPool:
            value = (Failed(WorkerDied(_exit_code(procs))), 0.0)
    except BaseException:
        _kill(pool)
        raise
    pool.shutdown(wait=True)
    return value


def _exit_code(procs, wait_s: float = 5.0) -> int | None:
    """The exit code of the dead worker among ``procs``, waiting up to ``wait_s`` for it.

    The pool's own manager thread reaps its dead workers too: when it wins the race for the
    status, a ``join`` here returns with ``exitcode`` still unset until that thread has
    stored it, so the code is polled, not read once.
    """
    deadline = time.monotonic() + wait_s
    while True:
        for p in procs:
            p.join(0.05)
        codes = [p.exitcode for p in procs if p.exitcode is not None]
        if codes or time.monotonic() >= deadline:
            return next((c for c in codes if c), codes[0] if codes else None)
