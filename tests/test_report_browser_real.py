"""The report ``crossval report --animations`` writes, opened in headless Chromium (the browser and
its checks of ``browser.py``): not blank, every figure loaded once, no console error,
the summary first, no literal ``**`` nor "issue", the clip's poster frame showing the analytic ghost
on the twin; and its ``summary.json``, which keeps its former keys and gains the headlines."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from browser import browser, blank_reason, images_not_loaded, images_shown_twice, text_problems  # noqa: F401


@pytest.fixture(scope="module")
def real_report(tmp_path_factory) -> Path:
    """``crossval report --animations`` for the shell pendulum (full run and its clip, ~25 s)."""
    from crossval.cli import main
    out = tmp_path_factory.mktemp("real") / "report"
    assert main(["report", "--system", "shell_pendulum", "--out", str(out), "--quiet", "--animations"]) == 0
    return out / "index.html"


def ghost_on_twin(rgb: np.ndarray, colour, reach: int = 3) -> bool:
    """Pixels of the ghost's outline ``colour`` (RGB 0-255) beside the twin's blue shell, in a frame."""
    px = rgb[..., :3].astype(int)
    ghost = np.abs(px - np.asarray(colour)).max(-1) <= 12
    r, g, b = px[..., 0], px[..., 1], px[..., 2]
    twin = (b > r + 25) & (b > g)
    near = twin.copy()
    for axis in (0, 1):
        for k in range(1, reach + 1):
            near |= np.roll(twin, k, axis) | np.roll(twin, -k, axis)
    return int((ghost & near).sum()) > 20


def test_real_report_in_a_browser(browser, real_report):
    """The page crossval writes: not blank, every figure loaded once, no console error, summary first,
    no literal ** nor "issue", and the clip's poster frame shows the analytic ghost on the twin."""
    browser.open(real_report)
    assert blank_reason(browser.screenshot()) == ""
    assert browser.evaluate("document.images.length") >= 3
    assert images_not_loaded(browser) == [] and images_shown_twice(browser) == []
    assert browser.problems() == []
    assert text_problems(browser) == []
    first = browser.evaluate("document.querySelector('table').className")
    assert "summary" in first, first                   # the landing table comes first
    html = real_report.read_text()
    assert "/tmp/" not in html and "shared/seeds" not in html
    poster = browser.evaluate("document.querySelector('video').poster")
    loaded = browser.evaluate(f"new Promise(r => {{const i = new Image(); i.onload = () => r(i.naturalWidth);"
                              f"i.onerror = () => r(0); i.src = {json.dumps(poster)};}})")
    assert loaded > 0 and poster.startswith("file://")
    from urllib.parse import urlparse
    from urllib.request import url2pathname
    with Image.open(url2pathname(urlparse(poster).path)) as im:
        frame = np.asarray(im.convert("RGB"))
    assert ghost_on_twin(frame, (255, 102, 0)), "the ghost's outline is not seen on the twin"
    assert "real time" in browser.evaluate("document.querySelector('figure.clip figcaption').textContent")


def test_real_report_summary_keeps_its_keys_and_gains_headlines(real_report):
    """summary.json: every former key kept, and one headline per scenario with its anchor and margin."""
    data = json.loads((real_report.parent / "summary.json").read_text())
    assert {"mujoco_version", "numpy_version", "scipy_version", "python_version", "created", "wall_s",
            "passed", "systems", "cases", "errata", "headlines"} <= set(data)
    heads = {h["scenario"]: h for h in data["headlines"]}
    assert set(heads) == {"open_loop", "closed_loop", "equations"}
    eq = heads.pop("equations")            # the equation check's row: a ratio, over states not a run
    assert eq["unit"] == "1" and eq["filter"] is None and eq["met"] and eq["margin"] <= 1
    assert data["equations"][0]["system"] == "shell_pendulum" and data["equations"][0]["passed"]
    for h in heads.values():
        assert set(h) >= {"system", "scenario", "quantity", "value", "unit", "tolerance", "margin", "anchor",
                          "anchor_kind", "window_s", "duration_s", "filter"}
        assert h["filter"] is None and h["window_s"] == [0.0, h["duration_s"]] and h["unit"] == "m"
        assert h["margin"] == pytest.approx(h["value"] / h["tolerance"]) and h["met"] is (h["margin"] <= 1)
    assert (heads["open_loop"]["anchor_kind"], heads["closed_loop"]["anchor_kind"]) == ("paper", "aim")
    assert all("expected" in c for c in data["cases"])


def test_ghost_check_can_fail():
    assert not ghost_on_twin(np.zeros((40, 40, 3), np.uint8), (255, 102, 0))
    frame = np.zeros((40, 40, 3), np.uint8)
    frame[10:30, 10:30] = (40, 60, 200)                     # a blue shell...
    frame[8:10, 10:30] = (255, 102, 0)                      # ...ringed by the orange outline
    frame[30:32, 10:30] = (255, 102, 0)
    assert ghost_on_twin(frame, (255, 102, 0))
