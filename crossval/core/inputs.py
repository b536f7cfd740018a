"""A user's own inputs: a CSV file (or an array) held under the same zero-order hold.

File layout: a header ``time,<name>,<name>...`` and one row per sample.  Each
``<name>`` is an actuator of the MJCF (or the analytic model's input channel it
drives, as the system maps them); its value is the model's physical input
(e.g. the motor torque in N m) and is held from its row's time until the next
row's.  Sample times must start at 0, increase strictly, and fall on
hold-period boundaries of the scenario the input replaces (its duration, hold
period and initial state are kept); a time off a boundary is refused with the
row number rather than silently shifted.  The last row's values are held to the
end of the scenario; a row after its end is refused with its row number (the
scenario keeps its duration).  A UTF-8 byte-order mark (Excel's "CSV UTF-8") is
accepted; a value beyond :data:`LARGEST` in magnitude is refused with its row and
column, and a twin that becomes unstable under a user's input is blamed on the
input's largest value, by row and column (:class:`UserInput`).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .contract import Scenario
from .errors import SimulationError, UsageError
from .modelfile import not_a_file
from .signals import Held

#: the largest input magnitude accepted, in the channel's SI unit: far beyond any robot's
#: torque or speed, and where MuJoCo's own "huge value" guard (1e10, mjMAXVAL) is near
LARGEST = 1e12


def held_from_samples(times: np.ndarray, values: np.ndarray, period: float, n: int,
                      where: str = "input", rows: Sequence[int] | None = None) -> np.ndarray:
    """Per-period values ``(n, channels)`` from samples held until the next sample.

    ``rows`` are the samples' line numbers in the user's file, for the messages
    (default: sample numbers counted from 1).
    """
    rows = list(rows) if rows is not None else list(range(1, len(times) + 1))
    times = np.asarray(times, float)
    values = np.asarray(values, float).reshape(len(times), -1)
    if len(times) == 0:
        raise UsageError(f"{where}: no samples")
    if not np.all(np.isfinite(times)) or not np.all(np.isfinite(values)):
        bad = int(np.argmax(~(np.isfinite(times) & np.all(np.isfinite(values), axis=1))))
        raise UsageError(f"{where}: row {rows[bad]} holds a value that is not a finite number")
    if times[0] != 0.0:
        raise UsageError(f"{where}: the first sample must be at time 0, not {times[0]:g} s")
    if np.any(np.diff(times) <= 0):
        bad = int(np.argmax(np.diff(times) <= 0)) + 1
        raise UsageError(f"{where}: sample times must increase strictly (row {rows[bad]})")
    end = n * period
    late = times > end * (1 + 1e-12)
    if np.any(late):
        bad = int(np.argmax(late))
        raise UsageError(f"{where}: row {rows[bad]}: time {times[bad]:.9g} s is after the end of the "
                         f"scenario ({end:g} s), which keeps its duration: end the file there or "
                         "choose a longer scenario")
    k = np.round(times / period)
    off = np.abs(k * period - times) > 1e-9 * max(period, 1.0)
    if np.any(off):
        bad = int(np.argmax(off))
        raise UsageError(f"{where}: row {rows[bad]}: time {times[bad]:.9g} s is not on a hold-period "
                         f"boundary (period {period:g} s); resample the input onto multiples of "
                         "the period")
    idx = np.searchsorted(k.astype(int), np.arange(n), side="right") - 1
    return values[idx]


def read_csv(path: str | Path) -> tuple[list[str], np.ndarray, np.ndarray, list[int]]:
    """``(column names, times, values, line numbers)`` of an input file.

    Errors are UsageErrors naming the file and the line (the header is line 1).
    """
    path = Path(path)
    if (what := not_a_file(path)) is not None:
        raise UsageError(f"{path}: {what}")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            rows, lines = [], []
            for r in reader:
                if r and any(c.strip() for c in r):
                    rows.append(r)
                    lines.append(reader.line_num)
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: cannot be read ({exc})") from None
    except csv.Error as exc:             # a field over csv's limit (131,072 characters), a NUL...
        raise UsageError(f"{path}: row {reader.line_num}: {exc}") from None
    if not rows:
        raise UsageError(f"{path}: empty file")
    head = [c.strip() for c in rows[0]]
    if head[0] != "time" or len(head) < 2:
        shown = ",".join(head)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        raise UsageError(f"{path}: the header must be 'time,<actuator>,...', not {shown!r}")
    if len(rows) == 1:
        raise UsageError(f"{path}: a header and no data rows (give at least the row at time 0)")
    data = []
    for i, r in zip(lines[1:], rows[1:]):
        if len(r) != len(head):
            raise UsageError(f"{path}: row {i} has {len(r)} fields, the header {len(head)}")
        try:
            data.append([float(c) for c in r])
        except ValueError:
            shown = ",".join(r)
            shown = shown if len(shown) <= 80 else shown[:77] + "..."
            raise UsageError(f"{path}: row {i}: not a number in {shown!r}") from None
    arr = np.array(data, float).reshape(len(data), len(head))
    big = np.argwhere(np.isfinite(arr[:, 1:]) & (np.abs(arr[:, 1:]) > LARGEST))
    if len(big):
        row, col = big[0]
        raise UsageError(f"{path}: row {lines[1 + row]}, column {head[1 + col]!r}: "
                         f"{arr[row, 1 + col]:g} is beyond {LARGEST:g} in magnitude (SI units), "
                         "far outside what a simulation resolves in double precision")
    return head[1:], arr[:, 0], arr[:, 1:], lines[1:]


@dataclass(frozen=True)
class UserInput:
    """A user's input file, read: the ``law=`` hook of :func:`crossval.core.harness.run`.

    Calling it replaces a scenario's law (:func:`with_input`); :meth:`blame` turns a
    twin's instability under it into an error that names the file, and the row and
    column of its largest value, not the MJCF.
    """

    path: str
    columns: tuple[str, ...]
    times: np.ndarray
    values: np.ndarray
    lines: tuple[int, ...]
    actuators: Mapping[str, str]

    @classmethod
    def read(cls, path: str | Path, actuators: Mapping[str, str]) -> "UserInput":
        columns, times, values, lines = read_csv(path)
        return cls(str(path), tuple(columns), times, values, tuple(lines), dict(actuators))

    def __call__(self, scenario: Scenario) -> Scenario:
        return with_input(scenario, self.times, self.values, self.columns, self.actuators,
                          self.path, self.lines)

    def blame(self, exc: SimulationError) -> SimulationError:
        """The error of a twin that failed under this input, named by its largest value."""
        row, col = np.unravel_index(int(np.argmax(np.abs(self.values))), self.values.shape)
        return SimulationError(self.path, f"row {self.lines[row]}, column {self.columns[col]!r}: "
                               f"the twin became unstable under this input (its largest value, "
                               f"{self.values[row, col]:g}): {exc}")


def channels_from_columns(columns: Sequence[str], channels: Sequence[str],
                          actuators: Mapping[str, str], where: str) -> list[int]:
    """Column index of each law channel; a column may be named by channel or by actuator."""
    names = [actuators.get(c, c) for c in columns]
    unknown = [c for c, n in zip(columns, names) if n not in channels]
    if unknown:
        known = sorted(set(channels) | {a for a, ch in actuators.items() if ch in channels})
        raise UsageError(f"{where}: unknown input column {unknown[0]!r} (the scenario's inputs: "
                         f"{', '.join(known)})")
    missing = [ch for ch in channels if ch not in names]
    if missing:
        raise UsageError(f"{where}: no column for input {missing[0]!r}")
    return [names.index(ch) for ch in channels]


def with_input(scenario: Scenario, times, values, columns: Sequence[str],
               actuators: Mapping[str, str], where: str = "input",
               rows: Sequence[int] | None = None) -> Scenario:
    """The scenario with its law replaced by the given held samples (same duration and hold)."""
    channels = scenario.law().names
    order = channels_from_columns(columns, channels, actuators, where)
    per = held_from_samples(times, np.asarray(values, float)[:, order], scenario.hold_period,
                            scenario.periods, where, rows)
    return replace(scenario, law=partial(Held, tuple(channels), per, scenario.hold_period),
                   description=f"{scenario.description} — input replaced by {where}")
