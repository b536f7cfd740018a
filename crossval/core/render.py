"""The report renderer: a :class:`Report` in, ``report.md`` and ``index.html`` text out.

Pure: no files are read or written and nothing is run here; figures and
animations are referenced by the file names the sections list.

Both pages open with one summary table, one row per (system, scenario): the
scenario's headline figure with its unit, anchor, anchor kind (the paper's
figure, or our aim) and margin, the counts of its cases, its run time and a
verdict; the variants one row per file (collapsible to its scenarios). A
legend of the verdicts and the reasons of the anchors follow. Then each
system's section: its prose, figures (each once), animations (with a poster
frame), the errata table (collapsed, real errata first) and the case tables
grouped by scenario. The counting rules are in :mod:`crossval.core.report_model`.
"""
from __future__ import annotations

import html
import math

from . import markdown as md
from .contract import Headline
from .page_assets import CSS, SCRIPT
from .records import CaseRecord, Erratum
from .report_model import (CLASS, LEGEND, Counts, Report, Section, SummaryRow, anchor_notes, check, count,
                           errata_counts, errata_in_order, fmt, formula, group_by_scenario, group_label,
                           groups, margin_text, metric_unit, scenario_anchor, summary_rows, tolerance_text,
                           totals_line, unshown_figures, verdict)

__all__ = ["Counts", "Headline", "Report", "Section", "SummaryRow", "check", "count", "fmt",
           "group_by_scenario", "render_html", "render_markdown", "scenario_anchor", "summary_rows",
           "tolerance_text", "verdict"]

CASE_COLUMNS = ["scenario", "reference", "candidate", "metric", "value", "unit", "tolerance", "verdict",
                "reason"]
ERRATA_COLUMNS = ["source", "item", "printed", "derived", "verdict", "evidence"]
SUMMARY_COLUMNS = ["system", "scenario", "headline", "value", "unit", "anchor", "kind", "margin", "ok", "FAIL",
                   "outside", "informational", "time [s]", "verdict"]
_NUMERIC = {"value", "tolerance", "margin", "ok", "FAIL", "outside", "informational", "time [s]"}


def _row_cells(r: SummaryRow) -> dict[str, str]:
    """The summary row's cells as text (both pages)."""
    h, t = r.headline, r.tightest
    if r.section.per_file:
        head = (f"tightest case: {t.metric} ({t.scenario})" if t else
                f"outside the analytic model: {r.outside_note}" if r.outside_note else "-")
        value, unit = (fmt(t.value), metric_unit(t.metric)) if t else ("-", "")
        anchor, kind = ("its tolerance", "-") if t else ("-", "-")
        margin = fmt(t.value / t.tolerance) if t else "-"
    else:
        head = h.quantity if h else "-"
        value, unit = (fmt(h.value), h.unit) if h else ("-", "")
        anchor, kind, margin = (h.anchor, h.anchor_kind, margin_text(h)) if h else ("-", "-", "-")
    n = r.counts
    return {"system": r.section.system, "scenario": group_label(r.section, r.key), "headline": head,
            "value": value, "unit": unit, "anchor": anchor, "kind": kind, "margin": margin,
            "ok": str(n.passed), "FAIL": str(n.failed), "outside": str(n.outside),
            "informational": str(n.informational), "time [s]": f"{r.wall_s:.1f}", "verdict": n.verdict}


def _sort_values(r: SummaryRow) -> dict[str, float | None]:
    h, t, n = r.headline, r.tightest, r.counts
    if r.section.per_file:
        value, margin = (t.value, t.value / t.tolerance) if t else (None, None)
    else:
        value, margin = (h.value, h.margin) if h else (None, None)
    return {"value": value, "margin": margin, "ok": n.passed, "FAIL": n.failed, "outside": n.outside,
            "informational": n.informational, "time [s]": r.wall_s}


def _case_cells(case: CaseRecord, with_model: bool) -> list[str]:
    cells = [case.scenario, case.reference, case.candidate, case.metric, fmt(case.value),
             metric_unit(case.metric), tolerance_text(case), verdict(case), case.note]
    return cells + [case.model] if with_model else cells


def _errata_cells(e: Erratum) -> list[str]:
    return [e.source, e.item, formula(e.printed), formula(e.derived), e.verdict, e.evidence]


# ---------------------------------------------------------------- Markdown

def _md_summary(report: Report) -> list[str]:
    out = ["| " + " | ".join(SUMMARY_COLUMNS) + " |", "|" + "---|" * len(SUMMARY_COLUMNS)]
    for r in summary_rows(report):
        c = {k: md.cell(v) for k, v in _row_cells(r).items()}
        c["system"] = f"[{c['system']}](#{r.section.anchor})"
        per = "; ".join(f"{sc}: {n.text()}" for sc, n in r.groups)
        c["scenario"] = f"[{c['scenario']}](#{scenario_anchor(r.section, r.key)})" + (
            f" ({md.cell(per)})" if per else "")
        c["verdict"] = "**FAIL**" if r.counts.verdict == "FAIL" else c["verdict"]
        out.append("| " + " | ".join(c[k] for k in SUMMARY_COLUMNS) + " |")
    return out


def _md_legend(report: Report) -> list[str]:
    out = ["Legend: " + "; ".join(f"*{md.cell(k)}*: {md.cell(v)}" for k, v in LEGEND) + ".", ""]
    notes = anchor_notes(report)
    if notes:
        out += ["Anchors and their reasons:", ""]
        out += [f"* {md.cell(w)}: {md.cell(a)}. Why: {md.cell(why)}" for w, a, why in notes] + [""]
    return out


def _md_media(section: Section) -> list[str]:
    out = []
    for f in unshown_figures(section):
        out += [f"![{md.cell(f)}]({f})", ""]
    for a in section.animations:
        caption = md.cell(section.captions.get(a, a))
        if a.lower().endswith(".gif"):
            out += [f"![{caption}]({a})", ""]
        else:
            poster = section.posters.get(a)
            out += [f"[![{caption}]({poster})]({a})" if poster else f"[animation: {caption}]({a})", ""]
    return out


def _md_details(summary: str, body: list[str], is_open: bool = False) -> list[str]:
    return [f"<details{' open' if is_open else ''}><summary>{md.cell(summary)}</summary>", ""] + body + [
        "", "</details>", ""]


def _md_equations(section: Section) -> list[str]:
    """The equation-level check: its intro, the table (collapsed unless a record fails), the
    named terms."""
    from .equations import render as eq
    rep = section.equations
    out = [eq.intro(rep), ""]
    out += _md_details(f"equation table: {len(rep.records)} records", md.table(eq.COLUMNS, eq.rows(rep)),
                       not rep.passed)
    terms = eq.named(rep)
    if terms:
        out += ["Named terms:", ""] + [f"- {md.cell(t)}" for t in terms] + [""]
    return out


def _md_section(section: Section) -> list[str]:
    out = [f'<a id="{section.anchor}"></a>', "", f"## {md.cell(section.title)}", "",
           f"Compute time {section.wall_s:.1f} s.", ""]
    if section.equations is not None:
        out += _md_equations(section)
    out += [section.prose.strip(), ""]
    out += _md_media(section)
    if section.errata:
        rows = [_errata_cells(e) for e in errata_in_order(section.errata)]
        out += ["### Errata", ""] + _md_details(f"errata table: {errata_counts(section.errata)} (real errata "
                                                "first)", md.table(ERRATA_COLUMNS, rows))
    by = groups(section)
    if by:
        out += ["### Cases", ""]
    for key, cases in by.items():
        with_model = any(c.model for c in cases)
        n = count(cases)
        out += [f'<a id="{scenario_anchor(section, key)}"></a>', ""]
        out += _md_details(f"{group_label(section, key)}: {n.text()}",
                           md.table(CASE_COLUMNS + (["model"] if with_model else []),
                                    [_case_cells(c, with_model) for c in cases]),
                           bool(n.failed or n.outside > n.expected))
    return out


def render_markdown(report: Report) -> str:
    """``report.md``: summary table, legend, sections, references; readable as GitHub Markdown."""
    check(report)
    out = [f"# {md.cell(report.title)}", ""] + _md_summary(report)
    out += ["", md.cell(totals_line(report)), ""] + _md_legend(report)
    for s in report.sections:
        out += _md_section(s)
    if report.references:
        out += ['<a id="references"></a>', "", "## References", ""]
        out += [f"{i}. {md.cell(ref)}" for i, ref in enumerate(report.references, 1)] + [""]
    return "\n".join(out)


# ---------------------------------------------------------------- HTML


def _e(x: object) -> str:
    return html.escape(str(x), quote=True)


def _t(x: object) -> str:
    """A text cell: escaped, its exponent numbers kept whole on a line."""
    return md.nowrap_numbers(_e(x))


def _num_attr(x: float | None) -> str:
    """``data-v`` for numeric sorting (NaN and None sort last, in either direction)."""
    return "" if x is None or not math.isfinite(x) else f' data-v="{float(x)!r}"'


def _html_table(columns: list[str], rows: list[str], cls: str) -> str:
    head = "".join(f'<th scope="col">{_e(c)}</th>' for c in columns)
    return (f'<div class="wide"><table class="{cls}"><thead><tr>{head}</tr></thead><tbody>'
            + "".join(rows) + "</tbody></table></div>")


def _html_summary_row(r: SummaryRow) -> str:
    cells, sort = _row_cells(r), _sort_values(r)
    v = r.counts.verdict
    link = f'<a href="#{scenario_anchor(r.section, r.key)}">{_e(cells["scenario"])}</a>'
    if r.groups:
        link = (f'<details class="file"><summary>{link}</summary><ul>'
                + "".join(f"<li>{_e(sc)}: {_e(n.text())}</li>" for sc, n in r.groups) + "</ul></details>")
    tds = []
    for k in SUMMARY_COLUMNS:
        if k == "system":
            tds.append(f'<td><a href="#{r.section.anchor}">{_e(cells[k])}</a></td>')
        elif k == "scenario":
            tds.append(f"<td>{link}</td>")
        elif k == "verdict":
            tds.append(f'<td class="verdict v-{CLASS[v]}">{_e(v)}</td>')
        elif k in _NUMERIC:
            extra = ""
            if k == "margin" and r.headline is not None and r.headline.met is not None:
                extra = " meets" if r.headline.met else " misses"
            tds.append(f'<td class="num{extra}"{_num_attr(sort.get(k))}>{_e(cells[k])}</td>')
        else:
            tds.append(f"<td>{_t(cells[k])}</td>")
    return f'<tr class="{CLASS[v]}">' + "".join(tds) + "</tr>"


def _html_summary(report: Report) -> str:
    rows = [_html_summary_row(r) for r in summary_rows(report)]
    return _html_table(SUMMARY_COLUMNS, rows, "summary sortable")


def _html_legend(report: Report) -> str:
    items = "".join(f'<dt><span class="key v-{CLASS.get(k, "info")}">{_e(k)}</span></dt><dd>{_e(v)}</dd>'
                    for k, v in LEGEND)
    out = f'<dl class="legend">{items}</dl>'
    notes = anchor_notes(report)
    if notes:
        out += ('<details class="anchors" open><summary>Anchors and their reasons</summary><ul>'
                + "".join(f"<li><b>{_e(w)}</b>: {_t(a)}. Why: {_t(why)}</li>" for w, a, why in notes)
                + "</ul></details>")
    return out


def _html_media(section: Section) -> str:
    out = [f'<figure><img src="{_e(f)}" alt="{_e(f)}"><figcaption>{_e(f)}</figcaption></figure>'
           for f in unshown_figures(section)]
    for a in section.animations:
        caption = section.captions.get(a, a)
        poster = section.posters.get(a)
        media = (f'<img src="{_e(a)}" alt="{_e(caption)}">' if a.lower().endswith(".gif")
                 else f'<video src="{_e(a)}" controls loop muted preload="metadata"'
                      + (f' poster="{_e(poster)}"' if poster else "") + "></video>")
        out.append(f'<figure class="clip">{media}<figcaption>{_e(caption)}</figcaption></figure>')
    return "\n".join(out)


def _html_case_row(case: CaseRecord, with_model: bool) -> str:
    v = verdict(case)
    cls = CLASS[v]
    cells = _case_cells(case, with_model)
    tds = [f"<td>{_t(c)}</td>" for c in cells]
    tds[4] = f'<td class="num"{_num_attr(case.value)}>{_e(cells[4])}</td>'
    tds[6] = f'<td class="num"{_num_attr(case.tolerance)}>{_e(cells[6])}</td>'
    tds[7] = f'<td class="verdict v-{cls}">{_e(v)}</td>'
    return f'<tr class="{cls}">' + "".join(tds) + "</tr>"


def _html_cases(section: Section) -> str:
    out = []
    for key, cases in groups(section).items():
        with_model = any(c.model for c in cases)
        n = count(cases)
        is_open = bool(n.failed or n.outside > n.expected)
        rows = [_html_case_row(c, with_model) for c in cases]
        out.append(
            f'<details class="cases" id="{scenario_anchor(section, key)}" data-default-open="{str(is_open).lower()}"'
            f'{" open" if is_open else ""}><summary>{_e(group_label(section, key))}: '
            f'<span class="counts">{_e(n.text())}</span></summary>'
            + _html_table(CASE_COLUMNS + (["model"] if with_model else []), rows, "cases sortable")
            + "</details>")
    if not out:
        return ""
    box = '<input type="search" class="filter" placeholder="filter the cases" aria-label="filter the cases">'
    return "<h3>Cases</h3>\n" + box + "\n" + "\n".join(out)


def _html_errata(section: Section) -> str:
    rows = []
    for e in errata_in_order(section.errata):
        cls = {"erratum": "erratum", "ocr-noise": "ocr"}.get(e.verdict, "agrees")
        rows.append(f'<tr class="{cls}">' + "".join(f"<td>{_t(c)}</td>" for c in _errata_cells(e)) + "</tr>")
    return (f'<h3>Errata</h3><details class="errata"><summary>errata table: {_e(errata_counts(section.errata))}'
            " (real errata first, highlighted)</summary>" + _html_table(ERRATA_COLUMNS, rows, "errata sortable")
            + "</details>")


def _html_equations(section: Section) -> str:
    from .equations import render as eq
    rep = section.equations
    rows = ["<tr>" + "".join(f"<td>{_t(c)}</td>" for c in cells) + "</tr>" for cells in eq.rows(rep)]
    terms = eq.named(rep)
    named = ("<p>Named terms:</p><ul>" + "".join(f"<li>{_t(t)}</li>" for t in terms) + "</ul>"
             if terms else "")
    return (md.to_html(eq.intro(rep)) + f'<details class="equations"{"" if rep.passed else " open"}>'
            f"<summary>equation table: {len(rep.records)} records</summary>"
            + _html_table(eq.COLUMNS, rows, "equations sortable") + "</details>" + named)


def _html_section(section: Section) -> str:
    parts = [f'<section id="{section.anchor}"><h2>{_e(section.title)}</h2>',
             f'<p class="meta">Compute time {section.wall_s:.1f} s.</p>',
             _html_equations(section) if section.equations is not None else "",
             md.to_html(section.prose), _html_media(section)]
    if section.errata:
        parts.append(_html_errata(section))
    parts.append(_html_cases(section))
    return "\n".join(p for p in parts if p) + "\n</section>"


def render_html(report: Report) -> str:
    """``index.html``: a standalone page (inline CSS and script, no external resource)."""
    check(report)
    body = [f"<h1>{_e(report.title)}</h1>", _html_summary(report),
            f'<p class="totals">{_e(totals_line(report))}</p>', _html_legend(report)]
    body += [_html_section(s) for s in report.sections]
    if report.references:
        body.append('<section id="references"><h2>References</h2><ol>'
                    + "".join(f"<li>{_e(r)}</li>" for r in report.references) + "</ol></section>")
    return ("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(report.title)}</title><style>{CSS}</style></head><body>\n"
            + "\n".join(body) + f"\n<script>{SCRIPT}</script>\n</body></html>\n")
