"""The bad-input catalogue (issue 10), its rules and helpers: each fault a user tried, through the
real CLI (the cases: ``test_bad_input_models``, ``_options``, ``_outputs``, ``_processes``
beside this file; the fixtures ``cli`` and the environment's reset in ``conftest.py``).

Every case checks the rule of the README: the exit status (2 a user error, 3 outside
the analytic model, 1 a tolerance failed, 0 ok); one line on stderr naming the file,
field or option at fault; the output folder afterwards (unchanged, nothing new, never
a user's file deleted); and that an input error is found before any simulation: no
side is run (the harness's ``execute`` and the sweep's ``_execute`` are counted) and
the call returns within :data:`FAST_S`.

Bad models are MjSpec edits of the bundled files written with ``spec.to_xml()``,
except where MuJoCo's XML writer cannot express the fault, measured with MuJoCo 4.1:
it silently leaves out an attribute holding NaN (``solref="nan -4000"`` is written as
no solref at all), writes an infinite timestep as ``0``, compiles before writing (so a
value the compiler refuses cannot be written), and rounds to 6 significant digits
(the butterfly's plates then fail its 1e-9 m outline check). Those files are the
bundled file with one attribute set through ``xml.etree`` (:func:`xml_variant`).
Malformed XML and an ``<include>`` are written by hand. Reports and signals run in
subprocesses (:func:`reports`, three report runs); so do the cases about processes (a
parent killed with ``kill -9``, a stale lock, a worker killed mid-sweep, a user's function
that never returns, Ctrl-C while it hangs, FIFOs) and the interrupts sent at many points of
a sweep, fork hooks included; the rest runs ``crossval.cli.main`` in this process. Also
here: input files (rows after the end, a BOM, huge values, header-only, over-long fields),
``--systems`` files and unique names, a sweep's inputs inside its output, budgets, physical
plausibility and exit statuses. All four files: ~80 s on two cores.
"""
from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco

from crossval.cli import main
from crossval.core.outputs import MANIFEST
from crossval.systems import get_system



#: "before any simulation", as a time [s]: the refusals measured here take < 0.6 s in this
#: process (most < 0.05 s); the shell pendulum's quick open-loop run takes 2.2-2.7 s
FAST_S = 2.0
PLANAR, CONTACT = get_system("shell_pendulum").model_paths()
(SPHERICLE,) = get_system("sphericle").model_paths()
(BUTTERFLY,) = get_system("butterfly").model_paths()
RUN = ["run", "shell_pendulum", "--scenario", "open_loop", "--quick", "--quiet"]
SWEEP = ["sweep", "shell_pendulum", "--set", "pendulum.mass=1.5:2:2", "--jobs", "1", "--quiet"]
COMMON = {MANIFEST, "index.html", "report.md", "summary.json"}      # every report's files


# ---------------------------------------------------------------------------- helpers
@dataclass(frozen=True)
class Result:
    code: int
    out: str
    err: str
    wall_s: float
    simulated: int          # calls of the harness's execute or the sweep's _execute


def call(args, spy: list | None = None) -> Result:
    """``crossval ARGS`` in this process: status, stdout, stderr (Python level), wall time."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:            # argparse's refusals
            code = exc.code
    return Result(code, out.getvalue(), err.getvalue(), time.perf_counter() - t0,
                  len(spy) if spy is not None else -1)


def message(err: str) -> str:
    """The one line of stderr (argparse's usage block before its one-line error is allowed)."""
    lines = err.strip().splitlines()
    if lines and lines[0].startswith("usage:"):
        usage = lines[:-1]
        assert all(ln.startswith(("usage:", " ")) for ln in usage), err
        lines = lines[-1:]
    assert len(lines) == 1, f"not one line: {err!r}"
    return lines[0]


def refused(r: Result, code: int, *named: str) -> str:
    """Assert the rule for an input error; return its line."""
    assert r.code == code, (r.code, r.err)
    line = message(r.err)
    for name in named:
        assert str(name) in line, (name, line)
    assert r.simulated == 0, f"{r.simulated} simulation batches ran before the refusal"
    assert r.wall_s < FAST_S, f"refused after {r.wall_s:.1f} s"
    return line


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every entry below ``folder`` (links as their target) by relative path."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        out[rel] = (b"-> " + os.readlink(p).encode() if p.is_symlink() else
                    p.read_bytes() if p.is_file() else b"<dir>")
    return out


def leftovers(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir()
                  if ".staging-" in p.name or p.name.endswith(".crossval.lock"))


def spec_variant(path: Path, base: Path, edit) -> Path:
    spec = mujoco.MjSpec.from_file(str(base))
    edit(spec)
    path.write_text(spec.to_xml())
    return path


def xml_variant(path: Path, base: Path, where: str, attr: str, value: str,
                index: int | None = None) -> Path:
    """``base`` with one attribute (or one component of it) set, for what MjSpec cannot write."""
    tree = ET.parse(base)
    el = tree.getroot().find(where)
    assert el is not None and el.get(attr) is not None, f"{where} {attr} not in {base.name}"
    if index is not None:
        parts = el.get(attr).split()
        parts[index] = value
        value = " ".join(parts)
    el.set(attr, value)
    tree.write(path)
    return path


def timestep(base: Path) -> float:
    return mujoco.MjModel.from_xml_path(str(base)).opt.timestep


def _start(args, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "crossval.cli", *map(str, args), "--quiet"],
                            cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, umask=0o022)


def _staging(out: Path, child: subprocess.Popen, t0: float) -> float:
    """Wait until the run has opened its staging folder; return the time since its start."""
    while not list(out.parent.glob(f".{out.name}.staging-*")):
        assert child.poll() is None, child.communicate()
        assert time.perf_counter() - t0 < 30, "no staging folder after 30 s"
        time.sleep(0.05)
    return time.perf_counter() - t0


def _finish(child: subprocess.Popen) -> Result:
    try:
        out, err = child.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        raise
    return Result(child.returncode, out, err, 0.0, -1)


def _interrupted(out: Path, sig: int) -> Result:
    """A shell-pendulum report into ``out``, sent ``sig`` ~3 s in (to its process group, as
    Ctrl-C in a terminal or a supervisor's stop does)."""
    t0 = time.perf_counter()
    child = _start(["report", "--system", "shell_pendulum", "--out", out], out.parent)
    time.sleep(max(0.2, 3.0 - _staging(out, child, t0)))
    os.killpg(child.pid, sig)
    return _finish(child)


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux: /proc/PID/task/*/children)."""
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        with contextlib.suppress(FileNotFoundError):
            out += [int(c) for c in Path(f"/proc/{pid}/task/{task}/children").read_text().split()]
    return out


def _running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False

# ------------------------------------------------------------------------- budgets and hangs
TURNTABLE = Path(__file__).resolve().parents[2] / "examples" / "turntable"
HANGING = f"""\
import dataclasses, sys
sys.path.insert(0, {str(TURNTABLE)!r})
import turntable_system as ts
from crossval.systems import register


def to_mujoco(model, data, t, x, u, p):
    while True:             # a user's function that never returns
        pass


SHORT = dataclasses.replace(ts.ORBIT, t_final=0.5)   # the analytic side well inside the clock
SYSTEM = register(dataclasses.replace(ts.SYSTEM, name="hanging_turntable", to_mujoco=to_mujoco,
                                      scenario_list=[SHORT], convergence=None))
"""

