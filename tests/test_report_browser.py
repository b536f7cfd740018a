"""The rendered index.html in a real browser: headless Chromium over the DevTools protocol.

Chromium is driven through ``--remote-debugging-pipe`` (file descriptors 3
and 4, NUL-separated JSON), so the test needs no Python package beyond the
standard library.  It checks what a reader would see: a screenshot that is
not blank, every image decoded (``naturalWidth > 0``) and none shown twice, no
console error, no uncaught exception and no failed resource load, no literal
``**`` and no "issue" in the text, that sorting (``-`` last either way),
filtering (its counts follow) and the summary's links (they open their group)
work. The report ``crossval report --animations`` writes is opened in
``test_report_browser_real.py``.  The negative tests show each check failing
on a page built to fail it.

``.ci/install-chromium`` installs the Debian package; the tests are skipped
only when ``/usr/bin/chromium`` is still missing.
"""
from __future__ import annotations

import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from browser import browser, blank_reason, images_not_loaded, images_shown_twice, text_problems  # noqa: F401
from crossval.core.records import CaseRecord, Erratum, judge
from crossval.core.render import Headline, Report, Section, render_html

INSTALL = Path(__file__).resolve().parents[1] / ".ci" / "install-chromium"


# ---------------------------------------------------------------- the page under test

def _figure(path: Path) -> None:
    fig, ax = plt.subplots(figsize=(4, 2.5))
    t = np.linspace(0.0, 2.0, 200)
    ax.plot(t, np.sin(2 * np.pi * t), "b-", label="analytic")
    ax.plot(t, np.sin(2 * np.pi * t) * 0.98, "r--", label="MuJoCo")
    ax.legend()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _gif(path: Path) -> None:
    frames = []
    for k in range(4):
        im = Image.new("RGB", (60, 40), "white")
        im.paste((200, 30, 30), (10 * k, 10, 10 * k + 15, 30))
        frames.append(im)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=100, loop=0)


def _report(tmp_path: Path) -> Report:
    _figure(tmp_path / "ball_open_loop.png")
    _figure(tmp_path / "ball_extra.png")
    _gif(tmp_path / "ball_roll.gif")
    ball = [judge("ball", "open_loop", "analytic_C", "mujoco_planar", "ball_position_max_abs_m",
                  1.5e-10, 1e-8, 0.4, note="paper's Matlab vs Adams agreement"),
            judge("ball", "open_loop", "analytic_C", "mujoco_contact", "ball_position_max_abs_m",
                  2e-3, 1e-4, 0.9, note="contact softness | 0.1 mm"),
            judge("ball", "open_loop", "analytic_C", "analytic_excess", "ball_position_min_abs_m",
                  3.0, 0.01, 0.3, bound="min", note="the wrong model must be seen to be wrong"),
            judge("ball", "convergence", "analytic_C", "mujoco_RK4", "observed_order", 2.02, None, 2.1)]
    fly = [judge("butterfly", "pulse", "model_1", "mujoco", "spin_rms_rad_s", 4e-4, 1e-3, 1.2,
                 note="capsule jitter band"),
           CaseRecord("butterfly", "pulse", "scenario_premise", "mujoco", "rolling_margin", 0.2,
                      0.5, False, 1.2, "min", "N > m g / 2", "", True)]
    errata = [Erratum("butterfly", "Murad, eq. (5.1)", "mass", "m**2", "m**2", "agrees", "same"),
              Erratum("butterfly", "Surov et al., eq. (12)", "rolling term", "rho (w_b - th') = |ds/dt|",
                      "rho (w_b - th') = ds_p/dt", "erratum", "dynamic: outline rule misses by mm; a < b & c")]
    variants = [replace(judge("ball", "open_loop", "analytic_C", "mujoco_planar", "ball_position_max_abs_m",
                              v, 1e-8, 0.2), model=f"variants/{f}") for f, v in (("heavy.xml", 4e-9),
                                                                                ("heavy.xml", 5e-9),
                                                                                ("long.xml", 2e-9))]
    variants.append(CaseRecord("ball", "load", "model_premise", "mjcf", "premises_left_count", 1.0, 0.0, False,
                               0.0, "max", "COM off the arm", "variants/offset.xml", True, True))
    head = Headline("ball", "open_loop", "ball position, max |Δ| to analytic C", 1.5e-10, "m",
                    "paper (Matlab vs Adams): < 2e-8 m", 2e-8, "paper", "the paper's own figure", (0.0, 10.0), 10.0)
    sections = [
        Section("ball", "Pendulum-driven ball robot", "ball",
                "### Setup\n\nThe **planar** twin and `mujoco_contact`, **bold with `code`**.\n\n"
                "| a | b |\n|---|---|\n| x \\| y | 2 |\n\n![the figure](ball_open_loop.png)\n",
                ball, [], [head], ["ball_open_loop.png", "ball_extra.png"], ["ball_roll.gif"], 3.1),
        Section("butterfly", "Butterfly robot", "butterfly", "Frame and ball on a plate.", fly, errata,
                [Headline("butterfly", "pulse", "spin rms", 4e-4, "rad/s", "our aim", 1e-4, "aim", "a reason",
                          (0.0, 1.6), 1.6)], [], [], 1.4),
        Section("variants", "Variants", "variants", "Files.", variants, [], [], [], [], 0.6, per_file=True)]
    return Report("Cross-validation report", sections, {"MuJoCo": "3.3.0", "Python": "3.11"}, 4.6,
                  ["P. Ylikorpi et al., Dynamic modeling of a pendulum-driven ball robot, 2017."])


@pytest.fixture(scope="module")
def report_page(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    path = out / "index.html"
    path.write_text(render_html(_report(out)))
    return path


@pytest.fixture
def page(browser, report_page):
    """The browser showing the report (opened once; the tests below run in file order)."""
    if browser.current != report_page:
        browser.open(report_page)
    return browser


def test_page_is_not_blank(page):
    assert blank_reason(page.screenshot()) == ""


def test_every_image_loads(page):
    assert page.evaluate("document.images.length") == 3      # two PNG figures and the GIF
    assert images_not_loaded(page) == []


def test_no_image_twice(page):
    assert images_shown_twice(page) == []


def test_text_has_no_literal_bold_marks_nor_issue_wording(page):
    assert text_problems(page) == []


def test_no_console_errors(page):
    assert page.problems() == []


def test_errata_collapsed_real_first_and_pipe_in_one_cell(page):
    rows = page.evaluate("[...document.querySelectorAll('table.errata tbody tr')]"
                         ".map(r => [...r.cells].map(c => c.textContent))")
    assert rows == [["Surov et al., eq. (12)", "rolling term", "rho (w_b - th') = |ds/dt|",
                     "rho (w_b - th') = ds_p/dt", "erratum", "dynamic: outline rule misses by mm; a < b & c"],
                    ["Murad, eq. (5.1)", "mass", "m^2", "m^2", "agrees", "same"]]
    assert page.evaluate("document.querySelector('details.errata').open") is False
    assert page.evaluate("getComputedStyle(document.querySelector('table.errata tr.erratum td'))"
                         ".backgroundColor") == "rgb(253, 228, 228)"


def test_summary_links_reach_their_sections(page):
    missing = page.evaluate("[...document.querySelectorAll('a[href^=\"#\"]')]"
                            ".map(a => a.getAttribute('href').slice(1)).filter(id => !document.getElementById(id))")
    assert missing == []


def test_failing_group_is_open(page):
    state = page.evaluate("Object.fromEntries([...document.querySelectorAll('details[id]')]"
                          ".map(d => [d.id, d.open]))")
    assert state == {"ball-open_loop": True, "ball-convergence": False, "butterfly-pulse": True,
                     "variants-heavy": False, "variants-long": False, "variants-offset": False}
    fail_rows = page.evaluate("[...document.querySelectorAll('tr.fail')].map(r => r.closest('table').className)")
    assert fail_rows.count("cases sortable") == 1


def test_verdict_cells_are_red_and_green(page):
    colours = page.evaluate("Object.fromEntries([...document.querySelectorAll('table.summary td.verdict')]"
                            ".map(td => [td.textContent, getComputedStyle(td).backgroundColor]))")
    assert colours == {"FAIL": "rgb(198, 40, 40)", "-": "rgb(224, 224, 224)", "outside": "rgb(249, 168, 37)",
                       "ok": "rgb(46, 125, 50)", "outside, as expected": "rgb(253, 231, 169)"}
    ok = page.evaluate("getComputedStyle(document.querySelector('table.cases td.v-pass')).backgroundColor")
    assert ok == "rgb(46, 125, 50)"


def test_sorting_by_value(page):
    values = ("[...document.querySelectorAll('#ball-open_loop tbody tr')]"
              ".map(r => r.cells[4].textContent)")
    click = "document.querySelectorAll('#ball-open_loop th')[4].click()"
    assert page.evaluate(values) == ["1.5e-10", "0.002", "3"]
    page.evaluate(click)
    page.evaluate(click)                                        # ascending, then descending
    assert page.evaluate(values) == ["3", "0.002", "1.5e-10"]
    assert page.evaluate("document.querySelectorAll('#ball-open_loop th')[4].getAttribute('aria-sort')") \
        == "descending"
    page.evaluate(click)
    assert page.evaluate(values) == ["1.5e-10", "0.002", "3"]
    by_text = "document.querySelectorAll('#ball-open_loop th')[2].click()"
    page.evaluate(by_text)
    assert page.evaluate(values.replace("cells[4]", "cells[2]")) == \
        ["analytic_excess", "mujoco_contact", "mujoco_planar"]


def test_descending_sort_keeps_dashes_last(page):
    values = "[...document.querySelectorAll('table.summary tbody tr')].map(r => r.cells[7].textContent)"
    click = "document.querySelectorAll('table.summary th')[7].click()"
    page.evaluate(click)
    asc = page.evaluate(values)
    page.evaluate(click)
    desc = page.evaluate(values)
    dashes = asc.count("-")
    assert dashes >= 2 and asc[-dashes:] == ["-"] * dashes and desc[-dashes:] == ["-"] * dashes
    assert desc[:-dashes] == asc[:-dashes][::-1] and desc[0] == "4 (misses)"


def test_summary_link_opens_its_group(page):
    assert page.evaluate("document.getElementById('ball-convergence').open") is False
    page.evaluate("document.querySelector('table.summary a[href=\"#ball-convergence\"]').click()")
    assert page.evaluate("document.getElementById('ball-convergence').open") is True
    assert page.evaluate("location.hash") == "#ball-convergence"
    page.evaluate("document.getElementById('ball-convergence').open = false")
    rows = page.evaluate("[...document.querySelectorAll('table.summary tbody tr')].filter(r => "
                         "r.cells[0].textContent === 'variants').map(r => r.cells[1].textContent)")
    assert [r.split(".xml")[0] for r in rows] == ["heavy", "long", "offset"]   # one row per file


def test_filter_box(page):
    visible = ("[...document.querySelectorAll('#ball table.cases tbody tr')].filter(r => r.checkVisibility())"
               ".map(r => r.cells[2].textContent)")
    counts = ("Object.fromEntries([...document.querySelectorAll('#ball details.cases')]"
              ".map(d => [d.id, d.querySelector('.counts').textContent]))")
    before = page.evaluate(counts)
    assert before == {"ball-open_loop": "2 ok, 1 FAIL, 0 informational",
                      "ball-convergence": "0 ok, 0 FAIL, 1 informational"}
    page.evaluate("document.querySelector('#ball input.filter').focus()")
    page.call("Input.insertText", {"text": "RK4"})            # typed, as a reader would
    assert page.evaluate(visible) == ["mujoco_RK4"]
    assert page.evaluate("document.getElementById('ball-open_loop').open") is False
    assert page.evaluate(counts) == {"ball-open_loop": "0 of 3 match: 0 ok, 0 FAIL, 0 informational",
                                     "ball-convergence": "1 of 1 match: 0 ok, 0 FAIL, 1 informational"}
    clear = ("{const b = document.querySelector('#ball input.filter'); b.value = '';"
             "b.dispatchEvent(new Event('input'))}")
    page.evaluate(clear)
    page.call("Input.insertText", {"text": "softness"})      # one row of an open group
    assert page.evaluate(visible) == ["mujoco_contact"]
    page.evaluate(clear)
    assert sorted(page.evaluate(visible)) == ["analytic_excess", "mujoco_contact", "mujoco_planar"]
    assert page.evaluate("document.getElementById('ball-convergence').open") is False
    assert page.evaluate(counts) == before
    assert page.problems() == []


# ---------------------------------------------------------------- the checks can fail

def test_checks_catch_a_broken_page(browser, tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text("<!doctype html><html><body><img src='missing.png'>"
                   "<script>console.error('deliberate'); undefinedFunction();</script></body></html>")
    browser.open(bad)
    assert images_not_loaded(browser) == ["missing.png"]
    problems = browser.problems()
    assert any("deliberate" in p for p in problems), problems
    assert any("undefinedFunction" in p for p in problems), problems
    assert any("missing.png" in p for p in problems), problems
    assert blank_reason(browser.screenshot()) != ""


def test_checks_catch_a_repeated_image_and_bad_text(browser, tmp_path):
    _figure(tmp_path / "f.png")
    bad = tmp_path / "twice.html"
    bad.write_text("<!doctype html><html><body><p>see the **bold** text of the issue</p>"
                   "<img src='f.png'><img src='f.png'></body></html>")
    browser.open(bad)
    assert images_shown_twice(browser) == [(tmp_path / "f.png").resolve().as_uri()]
    problems = text_problems(browser)
    assert len(problems) == 2 and "**bold**" in problems[0] and "issue" in problems[1]


def test_blank_check_catches_a_blank_page(browser, tmp_path):
    blank = tmp_path / "blank.html"
    blank.write_text("<!doctype html><html><body style='background:#fff'></body></html>")
    browser.open(blank)
    assert blank_reason(browser.screenshot()) == "one colour"
    assert browser.problems() == []


# ---------------------------------------------------------------- the install script

def _install(tmp_path: Path, chromium: Path) -> subprocess.CompletedProcess:
    bindir = tmp_path / "bin"                  # a PATH with `id` and without apt-get or sudo
    bindir.mkdir()
    (bindir / "id").symlink_to(shutil.which("id"))
    return subprocess.run([shutil.which("bash"), str(INSTALL)], capture_output=True, text=True, timeout=60,
                          env={"PATH": str(bindir), "CHROMIUM": str(chromium)})


def test_install_script_is_idempotent(tmp_path):
    present = tmp_path / "chromium"
    present.write_text("#!/bin/sh\n")
    present.chmod(0o755)
    r = _install(tmp_path, present)
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "")


def test_install_script_fails_loudly(tmp_path):
    r = _install(tmp_path, tmp_path / "missing")
    assert r.returncode != 0
    assert "install-chromium:" in r.stderr and "missing" in r.stderr, r.stderr
