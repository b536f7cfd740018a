"""Headless Chromium spoken to over the DevTools protocol, and what the browser tests check with it.

Chromium is driven through ``--remote-debugging-pipe`` (file descriptors 3 and 4, NUL-separated
JSON), so the tests need no Python package beyond the standard library. Used by
``test_report_browser.py`` and ``test_report_browser_real.py`` (the ``browser`` fixture is imported
there).
"""
from __future__ import annotations

import base64
import fcntl
import io
import json
import os
import select
import subprocess
import time
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--window-size=1280,1000"]
TIMEOUT_S = 30.0


def _high_fd(fd: int) -> int:
    """Move ``fd`` to a number >= 10, so that it cannot collide with fds 3 and 4 of the child."""
    new = fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10)
    os.close(fd)
    return new


class Browser:
    """Headless Chromium and one page, spoken to with the DevTools protocol over a pipe."""

    def __init__(self, profile: Path):
        to_r, to_w = map(_high_fd, os.pipe())
        from_r, from_w = map(_high_fd, os.pipe())
        cmd = [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe", "about:blank"]
        self.log = open(profile.parent / "chromium-stderr.txt", "wb")
        shell = f'exec "$@" 3<&{to_r} 4>&{from_w} {to_r}<&- {from_w}>&-'
        self.proc = subprocess.Popen(["bash", "-c", shell, "bash", *cmd], pass_fds=(to_r, from_w),
                                     stdin=subprocess.DEVNULL, stdout=self.log, stderr=self.log)
        os.close(to_r)
        os.close(from_w)
        self.out, self.inp = to_w, from_r
        self.buf, self.next_id, self.events, self.session, self.current = b"", 0, [], None, None

    def _recv(self, deadline: float) -> dict:
        while b"\0" not in self.buf:
            ready, _, _ = select.select([self.inp], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                raise TimeoutError("Chromium did not answer in time")
            chunk = os.read(self.inp, 1 << 20)
            if not chunk:
                raise EOFError("Chromium closed the DevTools pipe")
            self.buf += chunk
        msg, self.buf = self.buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method: str, params: dict | None = None, *, page: bool = True) -> dict:
        """Send one command and return its result; events that arrive meanwhile are kept."""
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if page:
            msg["sessionId"] = self.session
        os.write(self.out, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + TIMEOUT_S
        while True:
            reply = self._recv(deadline)
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self.events.append(reply)

    def open(self, path: Path) -> None:
        """Open ``path`` in a new tab and wait for its load event."""
        target = self.call("Target.createTarget", {"url": "about:blank"}, page=False)["targetId"]
        self.session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True},
                                 page=False)["sessionId"]
        self.events = []
        for domain in ("Runtime", "Log", "Page"):
            self.call(f"{domain}.enable")
        self.current = path
        self.call("Page.navigate", {"url": path.resolve().as_uri()})
        deadline = time.monotonic() + TIMEOUT_S
        while not any(e.get("method") == "Page.loadEventFired" for e in self.events):
            self.events.append(self._recv(deadline))
        # two animation frames and a pause: late console messages and image decoding arrive
        self.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        self.evaluate("new Promise(r => setTimeout(r, 200))")

    def evaluate(self, expression: str):
        """The value of a JavaScript expression (promises awaited); a thrown error raises."""
        r = self.call("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                           "awaitPromise": True})
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def screenshot(self) -> np.ndarray:
        """The viewport as an RGB(A) float array, decoded by matplotlib."""
        png = base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"])
        return mpimg.imread(io.BytesIO(png), format="png")

    def problems(self) -> list[str]:
        """Console errors and assertions, uncaught exceptions and error log entries (failed loads)."""
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled" and p["type"] in ("error", "assert"):
                out.append("console." + p["type"] + ": " + " ".join(str(a.get("value", a.get("description")))
                                                                    for a in p["args"]))
            elif m == "Runtime.exceptionThrown":
                d = p["exceptionDetails"]
                out.append("exception: " + d.get("exception", {}).get("description", d.get("text", "")))
            elif m == "Log.entryAdded" and p["entry"]["level"] == "error":
                out.append("log: " + p["entry"]["text"] + " " + p["entry"].get("url", ""))
        return out

    def close(self) -> None:
        try:
            self.call("Browser.close", page=False)
        except (EOFError, TimeoutError, OSError, RuntimeError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self.out)
        os.close(self.inp)
        self.log.close()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    if not CHROMIUM.exists():
        pytest.skip("/usr/bin/chromium is missing: .ci/install-chromium installs it (needs root and apt-get)")
    b = Browser(tmp_path_factory.mktemp("chromium") / "profile")
    yield b
    b.close()


def images_not_loaded(browser: Browser) -> list[str]:
    imgs = browser.evaluate("[...document.images].map(i => [i.getAttribute('src'), i.complete, i.naturalWidth])")
    return [src for src, complete, width in imgs if not (complete and width > 0)]


def images_shown_twice(browser: Browser) -> list[str]:
    """Image files shown more than once on the page (a figure embedded by the prose and again)."""
    srcs = browser.evaluate("[...document.images].map(i => i.src)")
    return sorted({s for s in srcs if srcs.count(s) > 1})


def text_problems(browser: Browser) -> list[str]:
    """Literal Markdown bold marks or the word "issue" in the text a reader sees."""
    text = browser.evaluate("document.body.innerText")
    out = ["literal ** in: " + text[max(i - 40, 0):i + 40] for i in [text.find("**")] if i >= 0]
    low = text.lower()
    return out + ["'issue' in: " + text[max(i - 40, 0):i + 40] for i in [low.find("issue")] if i >= 0]


def blank_reason(shot: np.ndarray) -> str:
    """Why a screenshot counts as blank ('' when it is not): one colour, or almost only background."""
    rgb = np.round(shot[..., :3] * 255).astype(np.uint32).reshape(-1, 3)
    colours, counts = np.unique(rgb[:, 0] << 16 | rgb[:, 1] << 8 | rgb[:, 2], return_counts=True)
    if len(colours) < 2:
        return "one colour"
    content = 1.0 - counts.max() / counts.sum()
    return f"only {content:.2%} of the pixels differ from the background" if content < 0.01 else ""
