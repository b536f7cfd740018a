"""Case records: one number compared against one tolerance.

The JSON layout of a record is a stable interface (other tools read
``summary.json``)::

    {"system": str, "scenario": str, "reference": str, "candidate": str,
     "metric": str, "value": float, "tolerance": float | null,
     "passed": bool, "wall_s": float}

``tolerance`` is ``None`` for figures that are reported but not judged (for
example an observed convergence order).  ``bound = "min"`` turns the
tolerance into a lower bound: the deliberately wrong *excess* variant must
differ from the correct model by at least that much.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field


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

    def to_json(self) -> dict:
        d = asdict(self)
        d["value"] = float(self.value)
        return d


def judge(system: str, scenario: str, reference: str, candidate: str, metric: str,
          value: float, tolerance: float | None, wall_s: float, *, bound: str = "max",
          note: str = "") -> CaseRecord:
    """Build a record and decide ``passed``.

    A NaN or infinite value never passes. With ``tolerance=None`` the record is
    informational and ``passed`` is True only if the value is finite.
    """
    value = float(value)
    finite = math.isfinite(value)
    if tolerance is None:
        passed = finite
    elif bound == "max":
        passed = finite and value <= tolerance
    elif bound == "min":
        passed = finite and value >= tolerance
    else:  # pragma: no cover - programming error
        raise ValueError(f"bound must be 'max' or 'min', not {bound!r}")
    return CaseRecord(system, scenario, reference, candidate, metric, value,
                      None if tolerance is None else float(tolerance), bool(passed),
                      float(wall_s), bound, note)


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


@dataclass
class ReportSection:
    """What one system contributes to ``crossval report``.

    ``markdown`` is the system's part of ``report.md`` (figures referenced by
    their file names, which live in the report folder); ``figures`` lists
    those file names.
    """
    system: str
    title: str
    markdown: str
    figures: list[str] = field(default_factory=list)
    cases: list[CaseRecord] = field(default_factory=list)
    errata: list[Erratum] = field(default_factory=list)
    wall_s: float = 0.0
