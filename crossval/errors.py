"""Exceptions raised by the cross-validation harness.

Every error names the file it concerns, so that a user who edited an MJCF
variant knows at once which file is wrong and why.
"""
from __future__ import annotations

from pathlib import Path


class CrossvalError(Exception):
    """Base class of all harness errors (the CLI maps it to exit status 2)."""


class ModelError(CrossvalError):
    """An MJCF file is unusable: syntax error, missing component, non-physical value."""

    def __init__(self, path: str | Path | None, message: str):
        self.path = None if path is None else Path(path)
        self.message = message
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(f"{where}{message}")

    def __reduce__(self):   # picklable, so that errors cross process boundaries intact
        return (type(self), (self.path, self.message))


class OutsideAnalyticModel(ModelError):
    """The MJCF is valid but describes a mechanism the analytic model cannot represent."""


class SimulationError(CrossvalError):
    """A simulation went wrong: NaN, MuJoCo warning, instability, solver failure."""

    def __init__(self, path: str | Path | None, message: str):
        self.path = None if path is None else Path(path)
        self.message = message
        where = f"{self.path}: " if self.path is not None else ""
        super().__init__(f"{where}{message}")

    def __reduce__(self):
        return (type(self), (self.path, self.message))
