"""The report renderer: a :class:`Report` in, ``report.md`` and ``index.html`` text out.

Pure: no files are read or written and nothing is run here; figures and
animations are referenced by the file names the sections list.

Both pages open with one summary table, one row per (system, scenario): the
scenario's headline quantity and value with its anchor, the counts of its
cases, its run time and a verdict. Then each system's section: its prose,
figures, animations, errata table and case tables grouped by scenario.

Counting rules (:func:`count`) follow :attr:`CaseRecord.verdict`:

* a case with ``tolerance is None`` is *informational* (verdict ``-``):
  counted on its own, never as a pass; only a non-finite informational value
  is a ``FAIL`` (the run broke);
* a judged case is ``ok`` when it passes, ``FAIL`` when it does not, and
  ``outside`` when it is a premise record that fails (the run left the
  analytic model's assumptions: neither a pass nor a disagreement);
* a row's verdict is FAIL if any case fails, else outside if any premise is
  left, else ok if any case passes, else ``-``. A case group is shown open
  when it holds a FAIL or an outside case.

Run time of a (system, scenario): the largest ``wall_s`` among its cases.
Systems stamp every record with the wall time of the run it comes from, and
many records share one run, so a sum would count that run many times; the
maximum is a lower bound. A section's own ``wall_s`` is its compute time (its simulations
and checks, summed: the systems of a report share one pool).
"""
from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass

from . import markdown as md
from .page_assets import CSS, SCRIPT
from .contract import Headline
from .records import CaseRecord, Erratum

_ANCHOR = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")
_VIDEO = (".mp4", ".webm")
CASE_COLUMNS = ["scenario", "reference", "candidate", "metric", "value", "tolerance", "verdict", "reason"]
ERRATA_COLUMNS = ["source", "item", "printed", "derived", "verdict", "evidence"]
SUMMARY_COLUMNS = ["system", "scenario", "headline", "value", "anchor", "ok", "FAIL", "outside",
                   "informational", "time [s]", "verdict"]


@dataclass
class Section:
    """What one system contributes; ``anchor`` is its HTML id and Markdown anchor.

    ``prose`` is Markdown (the subset of :mod:`crossval.core.markdown`);
    ``figures`` and ``animations`` are file names relative to the report
    folder; ``wall_s`` is the section's run time in seconds.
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
    """Case counts by verdict (see the module docstring); ``informational`` is never a pass."""
    passed: int
    failed: int
    outside: int
    informational: int

    @property
    def total(self) -> int:
        return self.passed + self.failed + self.outside + self.informational

    @property
    def verdict(self) -> str:
        """FAIL if any case fails, else outside if any premise is left, else ok if any passes, else -."""
        for v, n in (("FAIL", self.failed), ("outside", self.outside), ("ok", self.passed)):
            if n:
                return v
        return "-"

    def text(self) -> str:
        out = f"{self.passed} ok, {self.failed} FAIL, "
        out += f"{self.outside} outside, " if self.outside else ""
        return out + f"{self.informational} informational"


@dataclass(frozen=True)
class SummaryRow:
    """One (system, scenario) row of the summary table; ``wall_s`` as in the module docstring."""
    section: Section
    scenario: str
    headline: Headline | None
    counts: Counts
    wall_s: float


def fmt(x: float | None) -> str:
    """A number with 3 significant digits (``1.23e-10``, ``0.5``, ``123``); ``-`` for None."""
    return "-" if x is None else f"{float(x):.3g}"


_SHOWN = {"ok": "ok", "fail": "FAIL", "outside": "outside", "info": "-"}
_CLASS = {"ok": "pass", "FAIL": "fail", "outside": "outside", "-": "info"}


def verdict(case: CaseRecord) -> str:
    """The verdict cell: ``ok``, ``FAIL``, ``outside`` (premise left) or ``-`` (informational)."""
    return _SHOWN[case.verdict]


def tolerance_text(case: CaseRecord) -> str:
    """``≤ tol`` for an upper bound, ``≥ tol`` for a lower one, ``-`` when informational."""
    if case.tolerance is None:
        return "-"
    return ("≥ " if case.bound == "min" else "≤ ") + fmt(case.tolerance)


def count(cases: list[CaseRecord]) -> Counts:
    """Count cases by the rules of the module docstring."""
    verdicts = [verdict(c) for c in cases]
    return Counts(*(verdicts.count(v) for v in ("ok", "FAIL", "outside", "-")))


def group_by_scenario(cases: list[CaseRecord]) -> dict[str, list[CaseRecord]]:
    """Cases grouped by scenario, groups in order of first appearance."""
    groups: dict[str, list[CaseRecord]] = {}
    for c in cases:
        groups.setdefault(c.scenario, []).append(c)
    return groups


def scenario_anchor(section: Section, scenario: str) -> str:
    """The id of a scenario's case group inside a section."""
    return section.anchor + "-" + (re.sub(r"[^A-Za-z0-9_-]+", "-", scenario).strip("-") or "x")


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
            if not a.lower().endswith(_VIDEO + (".gif",)):
                raise ValueError(f"animation {a!r}: only .mp4, .webm and .gif are shown")
    ids = [s.anchor for s in report.sections] + [scenario_anchor(s, sc) for s in report.sections
                                                 for sc in dict.fromkeys(c.scenario for c in s.cases)]
    if len(set(ids)) != len(ids):
        twice = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"two sections or scenarios share an anchor: {twice}")


def summary_rows(report: Report) -> list[SummaryRow]:
    """One row per (system, scenario): headline scenarios first, then scenarios with cases only."""
    rows = []
    for s in report.sections:
        groups = group_by_scenario(s.cases)
        heads = {h.scenario: h for h in s.headlines}
        for scenario in dict.fromkeys([*heads, *groups]):
            cases = groups.get(scenario, [])
            wall = max((c.wall_s for c in cases), default=0.0)
            rows.append(SummaryRow(s, scenario, heads.get(scenario), count(cases), wall))
    return rows


def _totals_line(report: Report) -> str:
    n = count([c for s in report.sections for c in s.cases])
    env = ", ".join(f"{k} {v}" for k, v in report.environment.items())
    return (f"{n.total} cases: {n.text()}. "
            f"Total run time {report.wall_s:.1f} s. Environment: {env}.")


def _case_cells(case: CaseRecord, with_model: bool) -> list[str]:
    cells = [case.scenario, case.reference, case.candidate, case.metric, fmt(case.value),
             tolerance_text(case), verdict(case), case.note]
    return cells + [case.model] if with_model else cells


def _errata_cells(e: Erratum) -> list[str]:
    return [e.source, e.item, e.printed, e.derived, e.verdict, e.evidence]


# ---------------------------------------------------------------- Markdown

def _md_summary(report: Report) -> list[str]:
    out = ["| " + " | ".join(SUMMARY_COLUMNS) + " |", "|" + "---|" * len(SUMMARY_COLUMNS)]
    for r in summary_rows(report):
        h = r.headline
        cells = [f"[{md.cell(r.section.system)}](#{r.section.anchor})",
                 f"[{md.cell(r.scenario)}](#{scenario_anchor(r.section, r.scenario)})",
                 md.cell(h.quantity if h else "-"), md.cell(f"{fmt(h.value)} {h.unit}" if h else "-"),
                 md.cell(h.anchor if h else "-"), str(r.counts.passed), str(r.counts.failed),
                 str(r.counts.outside), str(r.counts.informational), f"{r.wall_s:.1f}",
                 "**FAIL**" if r.counts.verdict == "FAIL" else r.counts.verdict]
        out.append("| " + " | ".join(cells) + " |")
    return out


def _md_media(section: Section) -> list[str]:
    out = []
    for f in section.figures:
        out += [f"![{md.cell(f)}]({f})", ""]
    for a in section.animations:
        shown = f"![{md.cell(a)}]({a})" if a.lower().endswith(".gif") else f"[animation: {md.cell(a)}]({a})"
        out += [shown, ""]
    return out


def _md_section(section: Section) -> list[str]:
    out = [f'<a id="{section.anchor}"></a>', "", f"## {md.cell(section.title)}", "",
           f"Compute time {section.wall_s:.1f} s.", "", section.prose.strip(), ""]
    out += _md_media(section)
    if section.errata:
        rows = [_errata_cells(e) for e in section.errata]
        out += ["### Errata", ""] + md.table(ERRATA_COLUMNS, rows) + [""]
    groups = group_by_scenario(section.cases)
    if groups:
        out += ["### Cases", ""]
    for scenario, cases in groups.items():
        with_model = any(c.model for c in cases)
        n = count(cases)
        out += [f'<a id="{scenario_anchor(section, scenario)}"></a>', "",
                f"#### {md.cell(scenario)}: {n.text()}", ""]
        out += md.table(CASE_COLUMNS + (["model"] if with_model else []),
                        [_case_cells(c, with_model) for c in cases]) + [""]
    return out


def render_markdown(report: Report) -> str:
    """``report.md``: summary table, sections, references; readable as GitHub Markdown."""
    check(report)
    out = [f"# {md.cell(report.title)}", ""] + _md_summary(report) + ["", md.cell(_totals_line(report)), ""]
    for s in report.sections:
        out += _md_section(s)
    if report.references:
        out += ['<a id="references"></a>', "", "## References", ""]
        out += [f"{i}. {md.cell(ref)}" for i, ref in enumerate(report.references, 1)] + [""]
    return "\n".join(out)


# ---------------------------------------------------------------- HTML


def _e(x: object) -> str:
    return html.escape(str(x), quote=True)


def _num_attr(x: float | None) -> str:
    """``data-v`` for numeric sorting (NaN and None sort last)."""
    return "" if x is None or not math.isfinite(x) else f' data-v="{float(x)!r}"'


def _html_table(columns: list[str], rows: list[str], cls: str) -> str:
    head = "".join(f"<th>{_e(c)}</th>" for c in columns)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>' + "".join(rows) + "</tbody></table>"


def _html_summary(report: Report) -> str:
    rows = []
    for r in summary_rows(report):
        h, v = r.headline, r.counts.verdict
        cls = _CLASS[v]
        rows.append(
            f'<tr class="{cls}"><td><a href="#{r.section.anchor}">{_e(r.section.system)}</a></td>'
            f'<td><a href="#{scenario_anchor(r.section, r.scenario)}">{_e(r.scenario)}</a></td>'
            f"<td>{_e(h.quantity if h else '-')}</td>"
            f"<td{_num_attr(h.value if h else None)}>{_e(f'{fmt(h.value)} {h.unit}' if h else '-')}</td>"
            f"<td>{_e(h.anchor if h else '-')}</td>"
            f'<td data-v="{r.counts.passed}">{r.counts.passed}</td>'
            f'<td data-v="{r.counts.failed}">{r.counts.failed}</td>'
            f'<td data-v="{r.counts.outside}">{r.counts.outside}</td>'
            f'<td data-v="{r.counts.informational}">{r.counts.informational}</td>'
            f'<td data-v="{r.wall_s!r}">{r.wall_s:.1f}</td><td class="verdict v-{cls}">{_e(v)}</td></tr>')
    return _html_table(SUMMARY_COLUMNS, rows, "summary sortable")


def _html_media(section: Section) -> str:
    out = [f'<figure><img src="{_e(f)}" alt="{_e(f)}"><figcaption>{_e(f)}</figcaption></figure>'
           for f in section.figures]
    for a in section.animations:
        media = (f'<img src="{_e(a)}" alt="{_e(a)}">' if a.lower().endswith(".gif")
                 else f'<video src="{_e(a)}" controls loop muted></video>')
        out.append(f"<figure>{media}<figcaption>{_e(a)}</figcaption></figure>")
    return "\n".join(out)


def _html_case_row(case: CaseRecord, with_model: bool) -> str:
    v = verdict(case)
    cls = _CLASS[v]
    cells = _case_cells(case, with_model)
    tds = [f"<td>{_e(c)}</td>" for c in cells]
    tds[4] = f"<td{_num_attr(case.value)}>{_e(cells[4])}</td>"
    tds[5] = f"<td{_num_attr(case.tolerance)}>{_e(cells[5])}</td>"
    tds[6] = f'<td class="verdict v-{cls}">{_e(v)}</td>'
    return f'<tr class="{cls}">' + "".join(tds) + "</tr>"


def _html_cases(section: Section) -> str:
    out = []
    for scenario, cases in group_by_scenario(section.cases).items():
        with_model = any(c.model for c in cases)
        n = count(cases)
        is_open = bool(n.failed or n.outside)
        rows = [_html_case_row(c, with_model) for c in cases]
        out.append(
            f'<details id="{scenario_anchor(section, scenario)}" data-default-open="{str(is_open).lower()}"'
            f'{" open" if is_open else ""}><summary>{_e(scenario)}: {_e(n.text())}</summary>'
            + _html_table(CASE_COLUMNS + (["model"] if with_model else []), rows, "cases sortable")
            + "</details>")
    if not out:
        return ""
    box = '<input type="search" class="filter" placeholder="filter the cases" aria-label="filter the cases">'
    return "<h3>Cases</h3>\n" + box + "\n" + "\n".join(out)


def _html_section(section: Section) -> str:
    parts = [f'<section id="{section.anchor}"><h2>{_e(section.title)}</h2>',
             f'<p class="meta">Compute time {section.wall_s:.1f} s.</p>', md.to_html(section.prose),
             _html_media(section)]
    if section.errata:
        rows = ["<tr>" + "".join(f"<td>{_e(c)}</td>" for c in _errata_cells(e)) + "</tr>"
                for e in section.errata]
        parts.append("<h3>Errata</h3>" + _html_table(ERRATA_COLUMNS, rows, "errata sortable"))
    parts.append(_html_cases(section))
    return "\n".join(p for p in parts if p) + "\n</section>"


def render_html(report: Report) -> str:
    """``index.html``: a standalone page (inline CSS and script, no external resource)."""
    check(report)
    body = [f"<h1>{_e(report.title)}</h1>", _html_summary(report),
            f'<p class="totals">{_e(_totals_line(report))}</p>']
    body += [_html_section(s) for s in report.sections]
    if report.references:
        body.append('<section id="references"><h2>References</h2><ol>'
                    + "".join(f"<li>{_e(r)}</li>" for r in report.references) + "</ol></section>")
    return ("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(report.title)}</title><style>{CSS}</style></head><body>\n"
            + "\n".join(body) + f"\n<script>{SCRIPT}</script>\n</body></html>\n")
