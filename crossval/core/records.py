"""Tolerances, case records and errata rows: the judged output of the harness.

The JSON layout of a record is a stable interface (other tools read
``summary.json``)::

    {"system": str, "scenario": str, "reference": str, "candidate": str,
     "metric": str, "value": float, "tolerance": float | null,
     "passed": bool, "wall_s": float, "bound": "max" | "min", "note": str,
     "model": str, "premise": bool, "expected": bool,
     "verdict": "ok" | "fail" | "info" | "outside"}

``tolerance`` is ``None`` for figures that are reported but not judged (for
example an observed convergence order).  ``bound = "min"`` turns the
tolerance into a lower bound: the deliberately wrong *excess* variant must
differ from the correct model by at least that much.  ``note`` is the reason
of the tolerance.  A *premise* record (``reference = "scenario_premise"`` and
the like) that fails has the verdict ``"outside"``: the run left the analytic
model's assumptions, which is neither a pass nor a disagreement.  ``expected`` marks an
outside case that its file declares it is meant to be (a demonstration of the premise check):
shown as "outside, as expected" and not counted against the exit status.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

Bound = Literal["max", "min"]


@dataclass(frozen=True)
class Tolerance:
    """A limit on a metric and the reason for it.

    Parameters
    ----------
    limit : float or None
        The limit, in the metric's unit; ``None`` for an informational figure.
    reason : str
        Why this limit: the paper's figure, the integrator's order, the
        contact softness, a resolution... Shown beside every judged value.
    bound : {"max", "min"}
        ``"max"``: the value must not exceed the limit; ``"min"``: it must
        reach it (a wrong model must be seen to be wrong).
    """

    limit: float | None
    reason: str
    bound: Bound = "max"

    def __post_init__(self):
        if self.bound not in ("max", "min"):
            raise ValueError(f"bound must be 'max' or 'min', not {self.bound!r}")
        if not self.reason.strip():
            raise ValueError("every tolerance needs its reason")

    def admits(self, value: float) -> bool:
        """Whether ``value`` passes (a NaN or infinite value never does)."""
        value = float(value)
        if not math.isfinite(value):
            return False
        if self.limit is None:
            return True
        limit = float(self.limit)
        return bool(value <= limit if self.bound == "max" else value >= limit)


INFORMATIONAL = "informational"


@dataclass(frozen=True)
class CaseRecord:
    system: str
    scenario: str
    reference: str
    candidate: str
    metric: str
    value: float
    tolerance: float | None
    passed: bool
    wall_s: float
    #: ``"max"`` (value <= tolerance passes) or ``"min"`` (value >= tolerance passes).
    bound: str = "max"
    note: str = ""
    #: the MJCF file a case comes from when it is not the system's bundled model (variants)
    model: str = ""
    #: the record judges a premise of the analytic model (slip, lift-off, ...)
    premise: bool = False
    #: an outside case its file declares it is meant to be (``EXPECTED: outside``)
    expected: bool = False

    @property
    def verdict(self) -> str:
        """``"ok"``, ``"fail"``, ``"info"`` (not judged) or ``"outside"`` (premise left)."""
        if self.tolerance is None:
            return "info" if self.passed else "fail"
        if self.passed:
            return "ok"
        return "outside" if self.premise else "fail"

    def to_json(self) -> dict:
        d = asdict(self)
        d["value"] = float(self.value)
        d["verdict"] = self.verdict
        return d


def judge(system: str, scenario: str, reference: str, candidate: str, metric: str,
          value: float, tolerance: float | Tolerance | None, wall_s: float, *,
          bound: str = "max", note: str = "", premise: bool = False) -> CaseRecord:
    """Build a record and decide ``passed``.

    ``tolerance`` is a :class:`Tolerance` (its reason becomes the note) or a
    plain limit with ``bound`` and ``note``.  A NaN or infinite value never
    passes; with no limit the record is informational and passes only if the
    value is finite.
    """
    if not isinstance(tolerance, Tolerance):
        tolerance = Tolerance(tolerance, note or INFORMATIONAL, bound)
    value = float(value)
    limit = None if tolerance.limit is None else float(tolerance.limit)
    return CaseRecord(system, scenario, reference, candidate, metric, value, limit,
                      tolerance.admits(value), float(wall_s), tolerance.bound,
                      tolerance.reason, "", premise)


@dataclass(frozen=True)
class Erratum:
    """One row of a report's errata table: a printed formula against our derivation.

    ``verdict`` is one of ``"agrees"``, ``"ocr-noise"`` (the print is garbled but
    the intended formula agrees with the derivation) or ``"erratum"`` (the
    intended formula disagrees; ``evidence`` says how we know).
    """
    system: str
    source: str
    item: str
    printed: str
    derived: str
    verdict: str
    evidence: str

    def to_json(self) -> dict:
        return asdict(self)
