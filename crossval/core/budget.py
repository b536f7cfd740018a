"""Budgets: a run too long to be meant is refused before it starts; a side that hangs is stopped.

* **Steps.** A twin of a scenario of ``t_final`` seconds at timestep ``dt`` takes
  ``t_final / dt`` MuJoCo steps. :func:`check_steps` refuses, before any simulation,
  a plan whose twin (or whose analytic side's hold periods) would take more than
  :func:`max_steps` (``--max-steps``, default :data:`MAX_STEPS`, its reason in
  :data:`MAX_STEPS_REASON`): a timestep of 1e-7 s in a 10 s scenario is 1e8 steps,
  about 17 minutes per twin, and 1e-9 s asks for 74.5 GiB of recorded states.
* **A clock per side.** :func:`side_clock` stops a side (one simulation, a user's
  function inside it included) still running after :func:`side_timeout` seconds
  (``--side-timeout``, default :data:`SIDE_TIMEOUT`) with a one-line
  :class:`SideTimeout` naming the function it was in. It uses ``SIGALRM`` and so
  acts in a process's main thread only (a worker's, or a serial run's).

The options reach forked workers through environment variables
(:data:`STEPS_VAR`, :data:`TIMEOUT_VAR`), as ``--allow-outside-files`` does.
"""
from __future__ import annotations

import contextlib
import math
import os
import signal
import sys
import threading
from pathlib import Path

from .errors import SimulationError, UsageError

STEPS_VAR = "CROSSVAL_MAX_STEPS"
TIMEOUT_VAR = "CROSSVAL_SIDE_TIMEOUT"

#: MuJoCo steps (or hold periods) one simulation may take without ``--max-steps``
MAX_STEPS = 2_000_000
MAX_STEPS_REASON = ("about 17 times the longest bundled run (120,000 steps: the contact twin's "
                    "30 s closed loop); the bundled twins step at 6,000 to 86,000 steps/s on one "
                    "core here, so it is 25 s to 6 min of stepping, and a twin that records every "
                    "step (mujoco.rollout) holds about 160 bytes per step, 320 MB")
#: the reason, as the refusal says it
BUDGET_SHORT = ("17 times the longest bundled run; 25 s to 6 min of stepping for the bundled twins, "
                "320 MB of recorded states")
#: seconds one side may run without ``--side-timeout``: generous (the longest bundled side,
#: the timestep-convergence study, takes well under a minute)
SIDE_TIMEOUT = 1800.0


def _number(var: str, default: float) -> float:
    text = os.environ.get(var)
    try:
        return float(text) if text else default
    except ValueError:
        return default


def max_steps() -> int:
    """The step budget in force (``--max-steps``, else :data:`MAX_STEPS`)."""
    return int(_number(STEPS_VAR, MAX_STEPS))


def side_timeout() -> float:
    """The per-side wall-clock limit in force [s] (``--side-timeout``, else :data:`SIDE_TIMEOUT`)."""
    return _number(TIMEOUT_VAR, SIDE_TIMEOUT)


def set_from_options(max_steps_option: int | None, timeout_option: float | None) -> None:
    """Check ``--max-steps`` and ``--side-timeout`` and hand them to this process and its workers."""
    if max_steps_option is not None:
        if max_steps_option < 1:
            raise UsageError(f"--max-steps must be at least 1, not {max_steps_option}")
        os.environ[STEPS_VAR] = str(int(max_steps_option))
    if timeout_option is not None:
        if not (timeout_option > 0 and math.isfinite(timeout_option)):
            raise UsageError(f"--side-timeout must be a positive number of seconds, not "
                             f"{timeout_option:g}")
        os.environ[TIMEOUT_VAR] = repr(float(timeout_option))


def check_steps(where: str, scenario, timestep: float | None, path) -> None:
    """UsageError if ``scenario`` at ``timestep`` [s] needs more steps than the budget
    (``timestep`` None: only its hold periods are counted)."""
    limit = max_steps()
    counts = [(scenario.periods, f"hold periods (period {scenario.hold_period:g} s)")]
    if timestep is not None:
        steps = scenario.t_final / timestep if timestep > 0 else math.inf
        counts.insert(0, (steps, f"MuJoCo steps (timestep {timestep:g} s)"))
    for count, what in counts:
        if count > limit:
            raise UsageError(f"{path}: {where}/{scenario.name}: {scenario.t_final:g} s takes "
                             f"{count:.3g} {what}, more than the budget of {limit:,} per "
                             f"simulation ({BUDGET_SHORT}); give --max-steps to run it")


class SideTimeout(SimulationError):
    """A side ran longer than ``--side-timeout``."""


def _culprit(frame) -> str:
    """The innermost frame of the user's code (else the innermost), as ``name (file:line)``."""
    ours = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parents[2] /
                                                          "analytic"),
            sys.prefix, sys.base_prefix, sys.exec_prefix]
    first = frame
    while frame is not None:
        name = frame.f_code.co_filename
        if not any(name.startswith(p) for p in ours) and not name.startswith("<"):
            break
        frame = frame.f_back
    frame = frame or first
    if frame is None:
        return "an unknown function"
    return f"{frame.f_code.co_name} ({frame.f_code.co_filename}:{frame.f_lineno})"


@contextlib.contextmanager
def side_clock(label: str):
    """Stop the body with :class:`SideTimeout` after :func:`side_timeout` seconds (main thread).

    The alarm repeats every second once it has expired, and a body that returns after it
    expired raises too: a library that swallows the exception (scipy's integrators call
    Python back from compiled code) cannot keep a stopped side alive or pass off its result.
    """
    limit = side_timeout()
    if threading.current_thread() is not threading.main_thread() or not math.isfinite(limit):
        yield
        return
    where: list[str] = []

    def error() -> SideTimeout:
        return SideTimeout(None, f"{label}: still running after --side-timeout {limit:g} s, in "
                                 f"{where[0]}; stopped (give a larger --side-timeout if it is "
                                 "only slow)")

    def expired(signum, frame):
        if not where:
            where.append(_culprit(frame))
        raise error()
    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, limit, 1.0)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    if where:
        raise error()
