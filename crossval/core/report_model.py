"""What the report renderer draws: sections, counts, summary rows, the legend, and their checks.

Pure: no files, no formatting beyond the cell texts both pages share
(:mod:`crossval.core.render` writes them as Markdown and HTML).

Counting rules (:func:`count`) follow :attr:`CaseRecord.verdict`:

* a case with ``tolerance is None`` is *informational* (verdict ``-``):
  counted on its own, never as a pass; only a non-finite informational value
  is a ``FAIL`` (the run broke);
* a judged case is ``ok`` when it passes, ``FAIL`` when it does not, and
  ``outside`` when it is a premise record that fails (the run left the
  analytic model's assumptions: neither a pass nor a disagreement); an outside
  case its file declares it is meant to be (``expected``) is shown
  ``outside, as expected``;
* a row's verdict is FAIL if any case fails, else outside if any premise is
  left unexpectedly, else "outside, as expected" if one is left as declared,
  else ok if any case passes, else ``-``. A case group is shown open when it
  holds a FAIL or an unexpected outside case.

Run time of a row: the largest ``wall_s`` among its cases. Systems stamp every
record with the wall time of the run it comes from, and many records share
one run, so a sum would count that run many times; the maximum is a lower
bound. A section's own ``wall_s`` is its compute time (its simulations and
checks, summed: the systems of a report share one pool).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from .contract import Headline
from .records import CaseRecord, Erratum

_ANCHOR = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
VIDEO = (".mp4", ".webm")

#: (term, meaning) of the landing table's legend
LEGEND = [
    ("ok", "judged against its tolerance in this run, and within it"),
    ("FAIL", "judged, and beyond its tolerance (or the run broke)"),
    ("outside", "the run left a premise of the analytic model (slip, lift-off, ...): "
                "neither a pass nor a disagreement"),
    ("outside, as expected", "a file meant to leave the model (a demonstration of the premise check), "
                             "which did"),
    ("-", "informational: reported, not judged"),
    ("margin", "value / anchor (a headline) or value / tolerance (the tightest case of a file): "
               "at most 1 meets an upper bound"),
    ("paper, aim", "the anchor is a figure the source prints (paper) or one we set (aim, its reason "
                   "listed below the table)"),
]

#: metric-name endings and the unit they state (the project's naming rule for metrics)
_SUFFIX_UNITS = [("_rad_s", "rad/s"), ("_m_s", "m/s"), ("_Nm", "N m"), ("_rad", "rad"), ("_m", "m"),
                 ("_N", "N"), ("_s", "s"), ("_J", "J"), ("_ratio", "1"), ("_rel", "1"), ("_count", "1")]


@dataclass
class Section:
    """What one system contributes; ``anchor`` is its HTML id and Markdown anchor.

    ``prose`` is Markdown (the subset of :mod:`crossval.core.markdown`); ``figures`` and
    ``animations`` are file names relative to the report folder (a figure the prose embeds
    is not shown a second time); ``wall_s`` is the section's run time in seconds;
    ``posters`` names each animation's poster image and ``captions`` its caption;
    ``per_file`` groups the cases by their model file (the variants) instead of by scenario;
    ``equations`` is the equation-level check, if it ran.
    """
    system: str
    title: str
    anchor: str
    prose: str
    cases: list[CaseRecord]
    errata: list[Erratum]
    headlines: list[Headline]
    figures: list[str]
    animations: list[str]
    wall_s: float
    posters: dict[str, str] = field(default_factory=dict)
    captions: dict[str, str] = field(default_factory=dict)
    per_file: bool = False
    #: the equation-level check (an :class:`crossval.core.equations.EquationReport`), shown
    #: before the prose and the figures
    equations: object = None


@dataclass
class Report:
    """The whole report: sections in order, environment versions, total wall time [s], citations."""
    title: str
    sections: list[Section]
    environment: dict[str, str]
    wall_s: float
    references: list[str]


@dataclass(frozen=True)
class Counts:
    """Case counts by verdict (see the module docstring); ``informational`` is never a pass.

    ``expected`` counts the outside cases declared as meant (they are among ``outside``).
    """
    passed: int
    failed: int
    outside: int
    informational: int
    expected: int = 0

    @property
    def total(self) -> int:
        return self.passed + self.failed + self.outside + self.informational

    @property
    def verdict(self) -> str:
        """FAIL, outside, "outside, as expected", ok or - (the module docstring's order)."""
        if self.failed:
            return "FAIL"
        if self.outside > self.expected:
            return "outside"
        if self.outside:
            return "outside, as expected"
        return "ok" if self.passed else "-"

    def text(self) -> str:
        out = f"{self.passed} ok, {self.failed} FAIL, "
        if self.outside:
            out += f"{self.outside} outside" + (f" ({self.expected} as expected), " if self.expected else ", ")
        return out + f"{self.informational} informational"


@dataclass(frozen=True)
class SummaryRow:
    """One row of the summary table: a (system, scenario), or a model file of a per-file section.

    ``key`` is the scenario (or the file); ``groups`` the per-scenario counts of a file's row;
    ``tightest`` the judged case closest to its upper bound (a file's row).
    """
    section: Section
    key: str
    headline: Headline | None
    counts: Counts
    wall_s: float
    groups: tuple[tuple[str, Counts], ...] = ()
    tightest: CaseRecord | None = None
    #: a file's row: the reason of its first outside case (what left the analytic model)
    outside_note: str = ""

    @property
    def scenario(self) -> str:
        return self.key


def fmt(x: float | None) -> str:
    """A number with 3 significant digits (``1.23e-10``, ``0.5``, ``123``); ``-`` for None."""
    return "-" if x is None else f"{float(x):.3g}"


_SHOWN = {"ok": "ok", "fail": "FAIL", "outside": "outside", "info": "-"}
#: verdict text -> CSS class
CLASS = {"ok": "pass", "FAIL": "fail", "outside": "outside", "outside, as expected": "expected", "-": "info"}


def verdict(case: CaseRecord) -> str:
    """The verdict cell: ``ok``, ``FAIL``, ``outside``, ``outside, as expected`` or ``-``."""
    if case.verdict == "outside" and case.expected:
        return "outside, as expected"
    return _SHOWN[case.verdict]


def tolerance_text(case: CaseRecord) -> str:
    """``≤ tol`` for an upper bound, ``≥ tol`` for a lower one, ``-`` when informational."""
    if case.tolerance is None:
        return "-"
    return ("≥ " if case.bound == "min" else "≤ ") + fmt(case.tolerance)


def metric_unit(metric: str) -> str:
    """The unit a metric's name ends with (``_m`` -> ``m``, ``_rad_s`` -> ``rad/s``; ``""`` if none)."""
    return next((u for s, u in _SUFFIX_UNITS if metric.endswith(s)), "")


def count(cases: list[CaseRecord]) -> Counts:
    """Count cases by the rules of the module docstring."""
    verdicts = [verdict(c) for c in cases]
    expected = verdicts.count("outside, as expected")
    return Counts(verdicts.count("ok"), verdicts.count("FAIL"), verdicts.count("outside") + expected,
                  verdicts.count("-"), expected)


def groups(section: Section) -> dict[str, list[CaseRecord]]:
    """The section's cases grouped by scenario (or by model file, ``per_file``), in order of appearance."""
    out: dict[str, list[CaseRecord]] = {}
    for c in section.cases:
        out.setdefault(c.model if section.per_file else c.scenario, []).append(c)
    return out


def group_by_scenario(cases: list[CaseRecord]) -> dict[str, list[CaseRecord]]:
    """Cases grouped by scenario, groups in order of first appearance."""
    out: dict[str, list[CaseRecord]] = {}
    for c in cases:
        out.setdefault(c.scenario, []).append(c)
    return out


def group_label(section: Section, key: str) -> str:
    """A group's name as shown: the scenario, or the model file's name."""
    return key.rsplit("/", 1)[-1] if section.per_file else key


def scenario_anchor(section: Section, key: str) -> str:
    """The id of a case group (a scenario, or a model file) inside a section."""
    name = group_label(section, key).removesuffix(".xml")
    return section.anchor + "-" + (re.sub(r"[^A-Za-z0-9_-]+", "-", name).strip("-") or "x")


def tightest(cases: list[CaseRecord]) -> CaseRecord | None:
    """The judged upper-bound case closest to (or furthest beyond) its tolerance."""
    judged = [c for c in cases if c.tolerance and c.bound == "max" and math.isfinite(c.value)]
    return max(judged, key=lambda c: c.value / c.tolerance, default=None)


def summary_rows(report: Report) -> list[SummaryRow]:
    """Headline scenarios first, then scenarios with cases only; a per-file section one row per file."""
    rows = []
    for s in report.sections:
        by = groups(s)
        if s.per_file:
            for key, cases in by.items():
                per = tuple((sc, count(cs)) for sc, cs in group_by_scenario(cases).items())
                left = next((c.note for c in cases if c.verdict == "outside"), "")
                rows.append(SummaryRow(s, key, None, count(cases), max((c.wall_s for c in cases), default=0.0),
                                       per, tightest(cases), left))
            continue
        heads = {h.scenario: h for h in s.headlines}
        for key in dict.fromkeys([*heads, *by]):
            cases = by.get(key, [])
            rows.append(SummaryRow(s, key, heads.get(key), count(cases),
                                   max((c.wall_s for c in cases), default=0.0)))
    return rows


def margin_text(h: Headline | None) -> str:
    """``0.777 (meets)``, ``342 (misses)``, or ``-`` without a number."""
    if h is None or h.margin is None:
        return "-"
    return f"{fmt(h.margin)} ({'meets' if h.met else 'misses'})"


def headlines(report: Report) -> list[Headline]:
    return [h for s in report.sections for h in s.headlines]


def totals_line(report: Report) -> str:
    """The line under the summary table: every case counted, the headlines against their anchors."""
    n = count([c for s in report.sections for c in s.cases])
    heads = [h for h in headlines(report) if h.met is not None]
    missed = [f"{h.system} {h.scenario} ({fmt(h.margin)} x)" for h in heads if not h.met]
    env = ", ".join(f"{k} {v}" for k, v in report.environment.items())
    line = f"{n.total} cases: {n.text()}."
    if heads:
        line += (f" Headlines: {len(heads) - len(missed)} of {len(heads)} meet their anchor"
                 + (f"; missed: {', '.join(missed)}." if missed else "."))
    return line + f" Total run time {report.wall_s:.1f} s. Environment: {env}."


def anchor_notes(report: Report) -> list[tuple[str, str, str]]:
    """(where, anchor, reason) of every headline that states a reason, aims first."""
    heads = sorted((h for h in headlines(report) if h.reason), key=lambda h: h.anchor_kind != "aim")
    return [(f"{h.system} / {h.scenario}", h.anchor, h.reason) for h in heads]


def check(report: Report) -> None:
    """Refuse a report whose anchors or headlines are ambiguous or whose media are unknown."""
    seen = set()
    for s in report.sections:
        if not _ANCHOR.fullmatch(s.anchor) or s.anchor in seen or s.anchor == "references":
            raise ValueError(f"section anchor {s.anchor!r} is not a new [A-Za-z][A-Za-z0-9_-]* id")
        seen.add(s.anchor)
        keys = [(h.system, h.scenario) for h in s.headlines]
        if len(set(keys)) != len(keys) or any(h.system != s.system for h in s.headlines):
            raise ValueError(f"section {s.anchor}: one headline per scenario of system {s.system!r}: {keys}")
        partial = [f"{h.scenario} (window {h.window_s}, filter {h.filter!r})" for h in s.headlines
                   if not h.whole_run]
        if partial:
            raise ValueError(f"section {s.anchor}: a headline is the whole run on the raw signal; a windowed "
                             f"or filtered figure is a case, not a headline: {partial}")
        for a in s.animations:
            if not a.lower().endswith(VIDEO + (".gif",)):
                raise ValueError(f"animation {a!r}: only .mp4, .webm and .gif are shown")
    ids = [s.anchor for s in report.sections] + [scenario_anchor(s, k) for s in report.sections
                                                 for k in groups(s)]
    if len(set(ids)) != len(ids):
        twice = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"two sections or scenarios share an anchor: {twice}")


def unshown_figures(section: Section) -> list[str]:
    """The section's figures its prose does not embed already (each figure is shown once)."""
    return [f for f in section.figures if f"]({f})" not in section.prose]


_ERRATA_ORDER = {"erratum": 0, "ocr-noise": 1}


def errata_in_order(errata: list[Erratum]) -> list[Erratum]:
    """Real errata first, then OCR noise, then the rows that agree (stable within each)."""
    return sorted(errata, key=lambda e: _ERRATA_ORDER.get(e.verdict, 2))


def errata_counts(errata: list[Erratum]) -> str:
    """``8 errata, 2 OCR noise, 62 agree`` (the kinds present)."""
    n = {k: sum(e.verdict == k for e in errata) for k in ("erratum", "ocr-noise", "agrees")}
    parts = [f"{n['erratum']} errat{'um' if n['erratum'] == 1 else 'a'}"]
    parts += [f"{n['ocr-noise']} OCR noise"] if n["ocr-noise"] else []
    parts += [f"{n['agrees']} agree"]
    other = len(errata) - sum(n.values())
    return ", ".join(parts + ([f"{other} other"] if other else []))


def formula(text: str) -> str:
    """A printed or derived formula as shown: ``**`` (a power in code) as ``^``."""
    return text.replace("**", "^")
