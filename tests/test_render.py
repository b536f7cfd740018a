"""The report renderer: escaping, summary counts, grouping, open failing groups, table shapes."""
from __future__ import annotations

import html
import re
from html.parser import HTMLParser

import pytest

from crossval.core import markdown as md
from crossval.core.records import CaseRecord, Erratum, judge
from crossval.core.render import (Headline, Report, Section, count, fmt, render_html, render_markdown,
                                  summary_rows)

NASTY = "a | b < c & d"


class Page(HTMLParser):
    """Tables as lists of rows of cell texts, ids, details open state, and src/href values."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.tables, self.ids, self.details, self.urls = [], set(), {}, []
        self._cell = None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        self.urls += [a[k] for k in ("src", "href") if k in a]
        if tag == "details" and "id" in a:
            self.details[a["id"]] = "open" in a
        elif tag == "table":
            self.tables.append({"class": a.get("class", ""), "rows": []})
        elif tag == "tr":
            self.tables[-1]["rows"].append([])
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag):
        if tag in ("td", "th"):
            self.tables[-1]["rows"][-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)

    def table(self, cls: str) -> list[list[list[str]]]:
        return [t["rows"] for t in self.tables if t["class"] == cls]


def _cases() -> list[CaseRecord]:
    return [judge("ball", "open_loop", "analytic_C", "mujoco", "pos_max_m", 1.234e-10, 1e-8, 0.5, note=NASTY),
            judge("ball", "open_loop", "analytic_C", "excess", "pos_min_m", 0.3, 0.01, 0.7, bound="min",
                  note="must differ"),
            judge("ball", "open_loop", "analytic_C", "slow", "order", 2.0, None, 0.2),
            judge("ball", "closed_loop", "analytic_C", "mujoco", "pos_max_m", 2e-3, 1e-4, 1.5, note="soft"),
            judge("ball", "closed_loop", "analytic_C", "mujoco", "torque_rms", 0.1, None, 1.5),
            judge("ball", "convergence", "analytic_C", "mujoco", "order", 2.01, None, 3.0),
            judge("ball", "convergence", "analytic_C", "mujoco", "order2", float("nan"), None, 3.0),
            CaseRecord("ball", "contact", "scenario_premise", "mujoco", "margin", 0.2, 0.5, False, 0.4,
                       "min", "N > m g / 2", "", True)]


def _report(**section) -> Report:
    kw = dict(system="ball", title="Ball <robot>", anchor="ball",
              prose="### Hello\n\nSome **bold** and `a|b **c**`.\n\n| a | b |\n|---|---|\n| x \\| y | 2 |\n",
              cases=_cases(), errata=[Erratum("ball", "paper", "eq 3", NASTY, "x & y", "erratum", "num")],
              headlines=[Headline("ball", "open_loop", "ball position", 1.234e-10, "m", "paper: < 2e-8 m", 2e-8,
                                  "paper", "the paper's own figure", (0.0, 10.0), 10.0)],
              figures=["f.png"], animations=["roll.gif", "roll.mp4"], wall_s=5.0)
    kw.update(section)
    return Report("Cross-validation & co", [Section(**kw)], {"MuJoCo": "3.3"}, 6.0, ["A. Author, Title, 2020."])


def _md_tables(text: str) -> list[list[list[str]]]:
    tables, cur = [], None
    for line in text.splitlines():
        if line.startswith("|"):
            if cur is None:
                cur = []
                tables.append(cur)
            if not re.fullmatch(r"\|(---\|)+", line):
                cur.append(md.split_row(line))
        else:
            cur = None
    return tables


def test_fmt_three_significant_digits():
    assert [fmt(1.234e-10), fmt(0.5), fmt(123.4), fmt(1234.0), fmt(None), fmt(float("nan"))] == \
        ["1.23e-10", "0.5", "123", "1.23e+03", "-", "nan"]


def test_counts_keep_informational_apart():
    n = count(_cases())
    assert (n.passed, n.failed, n.outside, n.informational) == (2, 2, 1, 3)   # the NaN one is a FAIL
    rows = {r.scenario: r for r in summary_rows(_report())}
    assert list(rows) == ["open_loop", "closed_loop", "convergence", "contact"]
    assert (rows["open_loop"].counts.passed, rows["open_loop"].counts.informational) == (2, 1)
    assert rows["open_loop"].counts.verdict == "ok"
    assert rows["closed_loop"].counts.verdict == "FAIL"
    assert rows["contact"].counts.verdict == "outside"
    assert count([judge("s", "x", "r", "c", "m", 1.0, None, 0.1)]).verdict == "-"   # never a pass
    assert rows["convergence"].wall_s == 3.0 and rows["open_loop"].wall_s == 0.7      # max, not sum


def test_summary_table_in_both_pages():
    r = _report()
    page = Page(render_html(r))
    (summary,) = page.table("summary sortable")
    head, *body = summary
    assert head == ["system", "scenario", "headline", "value", "unit", "anchor", "kind", "margin", "ok", "FAIL",
                    "outside", "informational", "time [s]", "verdict"]
    assert [row[1] for row in body] == ["open_loop", "closed_loop", "convergence", "contact"]
    assert [row[8:12] for row in body] == [["2", "0", "0", "1"], ["0", "1", "0", "1"],
                                           ["0", "1", "0", "1"], ["0", "0", "1", "0"]]
    assert [row[-1] for row in body] == ["ok", "FAIL", "FAIL", "outside"]
    assert body[0][2:8] == ["ball position", "1.23e-10", "m", "paper: < 2e-8 m", "paper", "0.00617 (meets)"]
    (md_summary, *_) = _md_tables(render_markdown(r))
    assert [row[8:12] for row in md_summary[1:]] == [row[8:12] for row in body]
    assert [html.unescape(c) for c in md_summary[1][2:8]] == body[0][2:8]
    assert "8 cases: 2 ok, 2 FAIL, 1 outside, 3 informational" in render_markdown(r)


def test_escaping_pipe_lt_amp():
    r = _report()
    text = render_markdown(r)
    assert "| paper | eq 3 | a \\| b &lt; c &amp; d | x &amp; y | erratum | num |" in text
    page = Page(render_html(r))
    (errata,) = page.table("errata sortable")
    assert errata[1] == ["paper", "eq 3", NASTY, "x & y", "erratum", "num"]   # one cell, text intact
    cases = page.table("cases sortable")[0]
    assert cases[1][-1] == NASTY
    html_text = render_html(r)
    assert "Ball <robot>" not in html_text and "Ball &lt;robot&gt;" in html_text
    assert "<title>Cross-validation &amp; co</title>" in html_text
    assert "## Ball &lt;robot&gt;" in text and "# Cross-validation &amp; co" in text
    (prose_table,) = page.table("")
    assert prose_table == [["a", "b"], ["x | y", "2"]]


def test_markdown_tables_have_one_cell_per_column():
    tables = _md_tables(render_markdown(_report()))
    assert len(tables) == 1 + 1 + 1 + 4          # summary, prose, errata, four scenario groups
    for t in tables:
        assert {len(row) for row in t} == {len(t[0])}, t


def test_html_tables_have_one_cell_per_column():
    for t in Page(render_html(_report())).tables:
        assert {len(row) for row in t["rows"]} == {len(t["rows"][0])}, t


def test_grouping_and_failing_group_open():
    r = _report()
    page = Page(render_html(r))
    assert page.details == {"ball-open_loop": False, "ball-closed_loop": True,
                            "ball-convergence": True, "ball-contact": True}
    groups = page.table("cases sortable")
    assert [{row[0] for row in g[1:]} for g in groups] == [{"open_loop"}, {"closed_loop"},
                                                           {"convergence"}, {"contact"}]
    assert groups[0][0] == ["scenario", "reference", "candidate", "metric", "value", "unit", "tolerance",
                            "verdict", "reason"]
    assert [row[4:8] for row in groups[0][1:]] == [["1.23e-10", "m", "≤ 1e-08", "ok"], ["0.3", "m", "≥ 0.01", "ok"],
                                                   ["2", "", "-", "-"]]
    assert groups[3][1][7] == "outside"
    text = render_html(r)
    assert text.split("<h3>Cases</h3>")[1].count('<tr class="fail">') == 2   # the FAIL rows are marked
    assert text.split("<h3>Cases</h3>")[0].count('<tr class="fail">') == 2   # and so are the summary's
    assert "<details open><summary>closed_loop: 0 ok, 1 FAIL, 1 informational</summary>" in render_markdown(r)


def test_model_column_only_where_set():
    cases = [CaseRecord("ball", "variants", "analytic", "mujoco", "m", 1.0, 2.0, True, 0.1, model="heavy.xml"),
             *_cases()[:1]]
    groups = Page(render_html(_report(cases=cases))).table("cases sortable")
    assert groups[0][0][-1] == "model" and groups[0][1][-1] == "heavy.xml"
    assert groups[1][0][-1] == "reason"


def test_links_reach_anchors_and_nothing_is_external():
    r = _report()
    page = Page(render_html(r))
    local = [u[1:] for u in page.urls if u.startswith("#")]
    assert {"ball", "ball-open_loop", "ball-contact"} <= set(local) and set(local) <= page.ids
    assert sorted(u for u in page.urls if not u.startswith("#")) == ["f.png", "roll.gif", "roll.mp4"]
    text = render_html(r)
    assert "<link" not in text and "http" not in text
    assert '<video src="roll.mp4" controls loop muted preload="metadata">' in text
    md_text = render_markdown(r)
    for target in re.findall(r"\]\(#([^)]+)\)", md_text):
        assert f'<a id="{target}"></a>' in md_text
    assert "1. A. Author, Title, 2020." in md_text


def test_markdown_converter():
    out = md.to_html("# T <x>\n\nline one\nline two & more\n\n* **a**\n* `b|**c**`\n\n![alt](p.png)\n"
                     "[link](#ball)")
    assert out.splitlines() == [
        "<h1>T &lt;x&gt;</h1>", "<p>line one line two &amp; more</p>",
        "<ul><li><b>a</b></li><li><code>b|**c**</code></li></ul>",
        '<figure><img src="p.png" alt="alt"></figure>', '<p><a href="#ball">link</a></p>']
    assert md.split_row("| a \\| b | c |") == ["a | b", "c"]
    assert md.cell("x|y\n<z>") == "x\\|y &lt;z&gt;"
    with pytest.raises(ValueError, match="2 cells for 3 columns"):
        md.table(["a", "b", "c"], [["1", "2"]])


def test_refusals():
    with pytest.raises(ValueError, match="anchor"):
        render_html(_report(anchor="1 bad"))
    with pytest.raises(ValueError, match="animation"):
        render_markdown(_report(animations=["roll.avi"]))
    h = Headline("ball", "open_loop", "q", 1.0, "m", "a")
    with pytest.raises(ValueError, match="one headline per scenario"):
        render_html(_report(headlines=[h, h]))
    r = _report()
    r.sections.append(r.sections[0])
    with pytest.raises(ValueError, match="anchor"):
        render_html(r)
    twins = [judge("ball", name, "r", "c", "m", 1.0, 2.0, 0.1) for name in ("a b", "a-b")]
    with pytest.raises(ValueError, match="share an anchor"):
        render_html(_report(cases=twins))


def test_each_figure_shown_once():
    """A figure the prose embeds is not shown again from the section's figure list."""
    r = _report(prose="Text.\n\n![the figure](f.png)\n", figures=["f.png", "g.png"])
    text = render_html(r)
    assert text.count('src="f.png"') == 1 and text.count('src="g.png"') == 1
    assert render_markdown(r).count("(f.png)") == 1


def test_bold_around_code_is_rendered():
    """Markdown bold that holds a code span is bold, with no literal ** left."""
    out = md.inline("**What limits it (measured by `explain.py`).** Text and `a**b`")
    assert out == "<b>What limits it (measured by <code>explain.py</code>).</b> Text and <code>a**b</code>"


def test_errata_collapsed_real_first_formulas_readable():
    errata = [Erratum("ball", "paper", f"A{i}", "R**2", "R**2", "agrees", "same") for i in range(3)]
    errata.insert(2, Erratum("ball", "paper", "eq 9", "x**2", "2*x", "erratum", "differs"))
    page_text = render_html(_report(errata=errata))
    (rows,) = Page(page_text).table("errata sortable")
    assert [r[1] for r in rows[1:]] == ["eq 9", "A0", "A1", "A2"] and rows[1][2] == "x^2"
    assert '<details class="errata"><summary>errata table: 1 erratum, 3 agree' in page_text
    assert '<tr class="erratum">' in page_text
    text = render_markdown(_report(errata=errata))
    assert "<details><summary>errata table: 1 erratum, 3 agree" in text and "**2" not in text


def test_expected_outside_counted_and_shown():
    """An outside case meant to be outside is counted, shown "outside, as expected", and its group
    stays closed; an unexpected one opens its group."""
    meant = CaseRecord("ball", "load", "model_premise", "mjcf", "premises_left_count", 1.0, 0.0, False, 0.0,
                       "max", "COM off the arm", "variants/off.xml", True, True)
    n = count([meant])
    assert (n.outside, n.expected, n.verdict) == (1, 1, "outside, as expected")
    assert n.text() == "0 ok, 0 FAIL, 1 outside (1 as expected), 0 informational"
    assert count([meant, _cases()[-1]]).verdict == "outside"
    page = render_html(_report(cases=[meant]))
    assert "outside, as expected" in page and 'data-default-open="false"' in page
    files = Report("R", [Section("variants", "V", "variants", "", [meant], [], [], [], [], 0.1, per_file=True)],
                   {}, 0.1, [])
    (summary,) = Page(render_html(files)).table("summary sortable")
    assert summary[1][2] == "outside the analytic model: COM off the arm" and summary[1][-1] == "outside, as expected"


def test_per_file_section_one_summary_row_per_file():
    """The variants: one landing-table row per model file (its scenarios collapsed inside), the
    tightest case as its figure, and the cases grouped per file."""
    cases = [judge("ball", sc, "analytic", "mujoco", "x_max_abs_m", v, 1e-3, 0.1)
             for sc, v in (("a", 1e-4), ("b", 5e-4))]
    cases = [CaseRecord(**{**c.__dict__, "model": f"variants/{f}"}) for c, f in zip(cases * 2, ["p.xml"] * 2
                                                                                      + ["q.xml"] * 2)]
    r = Report("R", [Section("variants", "Variants", "variants", "", cases, [], [], [], [], 1.0, per_file=True)],
               {}, 1.0, [])
    rows = summary_rows(r)
    assert [(x.key, len(x.groups)) for x in rows] == [("variants/p.xml", 2), ("variants/q.xml", 2)]
    (summary,) = Page(render_html(r)).table("summary sortable")
    assert [row[1].split("a:")[0] for row in summary[1:]] == ["p.xml", "q.xml"]
    assert summary[1][2] == "tightest case: x_max_abs_m (b)" and summary[1][7] == "0.5"
    page = Page(render_html(r))
    assert {"variants-p", "variants-q"} <= page.ids


def test_headline_must_be_the_whole_run():
    late = Headline("ball", "open_loop", "q", 1.0, "m", "a", 2.0, "aim", "why", (0.0, 8.0), 10.0)
    with pytest.raises(ValueError, match="whole run on the raw signal"):
        render_html(_report(headlines=[late]))
    filtered = Headline("ball", "open_loop", "q", 1.0, "m", "a", 2.0, "aim", "why", (0.0, 10.0), 10.0, "low-pass")
    with pytest.raises(ValueError, match="whole run on the raw signal"):
        render_markdown(_report(headlines=[filtered]))
    with pytest.raises(ValueError, match="anchor_kind"):
        Headline("ball", "open_loop", "q", 1.0, "m", "a", 2.0, "ours")
    h = Headline("ball", "open_loop", "q", 3.0, "m", "a", 2.0, "aim", "why", (0.0, 10.0), 10.0)
    assert h.to_json() | {} == {"system": "ball", "scenario": "open_loop", "quantity": "q", "value": 3.0,
                                "unit": "m", "tolerance": 2.0, "margin": 1.5, "bound": "max", "met": False,
                                "anchor": "a", "anchor_kind": "aim", "reason": "why", "window_s": [0.0, 10.0],
                                "duration_s": 10.0, "filter": None}


def test_legend_reasons_and_missed_headline_in_the_totals():
    h = Headline("ball", "open_loop", "ball position", 3e-8, "m", "our aim: < 2e-8 m", 2e-8, "aim",
                 "because we say so", (0.0, 10.0), 10.0)
    r = _report(headlines=[h])
    text = render_html(r)
    assert "outside, as expected" in text and "informational: reported, not judged" in text
    assert "because we say so" in text and "1.5 (misses)" in text
    assert "Headlines: 0 of 1 meet their anchor; missed: ball open_loop (1.5 x)." in render_markdown(r)
    assert "issue" not in text.lower()


def test_numbers_with_exponents_never_wrap():
    """A browser may break after an exponent's hyphen ("1.78e-" / "14"): such numbers are kept in a
    no-wrap span, in prose and in table cells, and a link or code span is left as it is."""
    assert md.inline("to 1.78e-14 m, [x](#a1e-5) and `3e-4`") == \
        'to <span class="n">1.78e-14</span> m, <a href="#a1e-5">x</a> and <code>3e-4</code>'
    page = render_html(_report(prose="Agree to 1.78e-14 m."))
    assert '<span class="n">1.78e-14</span>' in page and "span.n{white-space:nowrap}" in page
    assert '<td class="num" data-v="1.234e-10">1.23e-10</td>' in page      # numeric cells: no wrap at all
