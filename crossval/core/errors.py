"""Exceptions of the harness, and the exit status each one maps to.

Every error names the file (or command-line option) it concerns, in one line,
so that a user who edited an MJCF variant knows at once what is wrong.

==========================  ====  =============================================
exception                   exit  meaning
==========================  ====  =============================================
:class:`UsageError`         2     bad command-line input (option, output folder)
:class:`ModelError`         2     an unusable MJCF (syntax, missing name, NaN...)
:class:`SimulationError`    2     a simulation went wrong (NaN, MuJoCo warning)
:class:`WorkerDied`         2     the process running a job died (out of memory, kill -9)
:class:`OutsideAnalyticModel` 3   a valid MJCF (or run) the analytic model cannot represent
==========================  ====  =============================================
"""
from __future__ import annotations

from pathlib import Path


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class CrossvalError(Exception):
    """Base class of all harness errors (the CLI maps it to exit status 2)."""

    exit_status = 2


class UsageError(CrossvalError):
    """Bad command-line input: an option's value, an output folder, an input file."""

    def __init__(self, message: str):
        self.message = _one_line(message)
        super().__init__(self.message)

    def __reduce__(self):
        return (type(self), (self.message,))


class _PathError(CrossvalError):
    def __init__(self, path: str | Path | None, message: str):
        self.path = None if path is None else Path(path)
        self.message = _one_line(message)
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(f"{where}{self.message}")

    def __reduce__(self):   # picklable, so that errors cross process boundaries intact
        return (type(self), (self.path, self.message))


class ModelError(_PathError):
    """An MJCF file is unusable: syntax error, missing component, non-physical value."""


class OutsideAnalyticModel(ModelError):
    """The MJCF is valid but describes a mechanism the analytic model cannot represent."""

    exit_status = 3


class SimulationError(_PathError):
    """A simulation went wrong: NaN, MuJoCo warning, instability, solver failure."""


class WorkerDied(SimulationError):
    """The worker process running a job died (the out-of-memory killer, a crash, kill -9).

    ``exitcode`` is the process's (negative: the signal that ended it).
    """

    def __init__(self, exitcode: int | None):
        self.exitcode = exitcode
        if exitcode is not None and exitcode < 0:
            import signal
            try:
                name = signal.Signals(-exitcode).name
            except ValueError:
                name = f"signal {-exitcode}"
            how = f"was killed by {name}" + (" (the out-of-memory killer sends it)"
                                              if name == "SIGKILL" else "")
        else:
            how = f"ended with exit status {exitcode}"
        super().__init__(None, f"the worker process running it {how}")

    def __reduce__(self):
        return (type(self), (self.exitcode,))
