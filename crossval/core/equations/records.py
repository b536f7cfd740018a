"""The equation-level check's results: terms, records, one report per system, and its JSON.

The JSON layout is a stable interface (other tools read it)::

    {"system": str, "states": int, "along": int, "seed": int, "box": str, "wall_s": float,
     "passed": bool,
     "records": [{"model": "analytic_C", "twin": "mujoco_planar", "equation": "theta_1",
                  "kind": "dynamics" | "kinematics", "unit": str,
                  "residual_max": float, "scale": float, "relative": float,
                  "value": float, "tolerance": float, "judged": str,
                  "bound": float, "passed": bool, "expected_defect": bool,
                  "defect_here": bool, "text": str, "note": str, "wall_s": float,
                  "terms": [{"kind": "configuration" | "input" | "velocity" | "inertia"
                                     | "kinematics",
                             "name": str, "value": float, "relative": float,
                             "coefficient": float | null, "flagged": bool, "text": str}]}]}

``relative`` is the residual over the scale of its terms (the largest over the states).
``value`` is what meets ``tolerance``, and ``judged`` says what it is: for a dynamics record
the largest relative residual of the equation and of each of its terms; for a kinematics
record the largest constraint velocity (m/s or rad/s) or map residual; for a deliberately
wrong model (``expected_defect``) the largest error of the named defect's coefficients
(infinite when the check flags other terms than the defect's, or misses one).  ``bound`` is
the difference step's error bound in the same measure as ``value``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from ..records import CaseRecord, judge

SCENARIO = "equations"


@dataclass(frozen=True)
class EquationTerm:
    kind: str
    name: str
    value: float
    relative: float
    coefficient: float | None
    flagged: bool
    text: str

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class EquationRecord:
    system: str
    model: str
    twin: str
    equation: str
    kind: str
    unit: str
    residual_max: float
    scale: float
    relative: float
    value: float
    tolerance: float
    judged: str
    bound: float
    passed: bool
    expected_defect: bool
    text: str
    terms: tuple[EquationTerm, ...]
    #: the tolerance's reason
    note: str = ""
    wall_s: float = 0.0
    #: a deliberately wrong model's defect is expected in this record
    defect_here: bool = False

    @property
    def flagged(self) -> list[EquationTerm]:
        return [t for t in self.terms if t.flagged]

    def to_json(self) -> dict:
        d = asdict(self)
        d["terms"] = [t.to_json() for t in self.terms]
        return d

    def case(self) -> CaseRecord:
        """The record as a case of ``summary.json`` (counted like every case; the verdict is
        recomputed from the value and the tolerance here, never copied)."""
        metric = f"{self.kind} {self.equation}: {self.judged}"
        note = self.note if not self.flagged and not self.expected_defect else f"{self.note}; {self.text}"
        return judge(self.system, SCENARIO, self.twin, self.model, metric, self.value,
                     self.tolerance, self.wall_s, note=note)


@dataclass
class EquationReport:
    """Every record of one system's check, and how it was sampled."""

    system: str
    records: list[EquationRecord]
    states: int
    along: int
    seed: int
    box: str
    wall_s: float = 0.0
    skipped: list[str] = field(default_factory=list)
    #: where the wall time went [s]: the reference runs, building the models, drawing the
    #: states, evaluating them (on ``jobs`` processes), judging
    stages_s: dict[str, float] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.records)

    def cases(self) -> list[CaseRecord]:
        return [r.case() for r in self.records]

    def to_json(self) -> dict:
        return {"system": self.system, "states": self.states, "along": self.along,
                "seed": self.seed, "box": self.box, "wall_s": self.wall_s,
                "stages_s": dict(self.stages_s),
                "passed": self.passed, "skipped": list(self.skipped),
                "records": [r.to_json() for r in self.records]}
