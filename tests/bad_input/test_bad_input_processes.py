"""Bad input, the processes (issue 10's catalogue): ``kill -9`` of a parallel sweep leaves no
worker and no held lock, a stale lock is taken over, a worker killed mid-sweep, interrupts at
many points of a sweep (fork hooks included), a user's function that never returns (the side
timeout, Ctrl-C while it hangs).  Each in a subprocess, so that a regression fails by a
timeout instead of hanging the suite.  The rules and helpers: :mod:`bad_input`.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import crossval.cli
import crossval.core.harness
import crossval.sweep
from crossval.core.outputs import MANIFEST, OutputFolder

from .catalogue import (SWEEP, call, message, refused, snapshot, leftovers, _start, _finish,
                        _children, _running, HANGING)


# ------------------------------------------------------- processes: orphans, locks, dead workers

@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux's /proc")
def test_kill_9_of_a_parallel_sweep_leaves_no_worker_and_no_held_lock(tmp_path):
    """Its workers die with it (a parent-death signal), so the next run takes the folder."""
    out = tmp_path / "sweep"
    child = _start(["sweep", "shell_pendulum", "--set", "pendulum.mass=1.5:2:2", "--jobs", "2",
                    "--out", out], tmp_path)
    t0 = time.perf_counter()
    while len(workers := _children(child.pid)) < 2:
        assert child.poll() is None, child.communicate()
        assert time.perf_counter() - t0 < 60, "no workers after 60 s"
        time.sleep(0.05)
    os.kill(child.pid, signal.SIGKILL)
    child.communicate(timeout=30)
    deadline = time.perf_counter() + 10
    while any(_running(w) for w in workers) and time.perf_counter() < deadline:
        time.sleep(0.05)
    alive = [w for w in workers if _running(w)]
    for w in alive:
        os.kill(w, signal.SIGKILL)
    assert alive == [], "workers outlived their killed parent"
    with OutputFolder(out, tool="crossval sweep") as folder:      # the lock is free
        folder.path("sweep.json").write_text("{}")
        folder.commit()
    assert leftovers(tmp_path) == []                               # the dead run's staging too


def _hold_lock(lock: Path, names: int) -> subprocess.Popen:
    """Another process holding ``lock`` with flock, the file naming process ``names``."""
    code = ("import fcntl, os, sys, time\n"
            "fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT, 0o666)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX)\n"
            "os.write(fd, (sys.argv[2] + ' crossval sweep\\n').encode())\n"
            "print('held', flush=True)\n"
            "time.sleep(120)\n")
    holder = subprocess.Popen([sys.executable, "-c", code, str(lock), str(names)],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline() == "held\n"
    return holder


@pytest.mark.parametrize("owner", ["gone", "alive"])
def test_a_lock_whose_owner_is_gone_is_taken_over(cli, tmp_path, owner):
    """The lock names the process that took it; held by others (orphans of a killed run)
    after that process is gone, it is stale and taken over. A live owner is refused, named."""
    out = tmp_path / "sweep"
    gone = subprocess.Popen(["true"])             # a process id that names no process now
    gone.wait()
    holder = _hold_lock(tmp_path / ".sweep.crossval.lock", gone.pid if owner == "gone" else os.getpid())
    try:
        if owner == "gone":
            with OutputFolder(out, tool="crossval sweep") as folder:
                folder.path("sweep.json").write_text("{}")
                folder.commit()
            assert (out / "sweep.json").read_text() == "{}" and leftovers(tmp_path) == []
        else:
            refused(cli(*SWEEP, "--out", out), 2, "another crossval run is writing this folder",
                    f"held by process {os.getpid()}")
            assert not out.exists()
    finally:
        holder.kill()
        holder.communicate()


def test_a_worker_killed_mid_sweep_leaves_the_other_variants_and_a_row_that_says_so(tmp_path,
                                                                                   monkeypatch):
    """The second of three variants kills its own worker (as the out-of-memory killer would):
    it is run again alone, dies again, and gets an error row naming the signal; the others
    complete and are written; exit 2."""
    real = crossval.sweep._run_variant

    def dies_on_the_second(task):
        if task[5] == 1:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(task)

    monkeypatch.setattr(crossval.sweep, "_run_variant", dies_on_the_second)
    out = tmp_path / "sweep"
    r = call(["sweep", "shell_pendulum", "--set", "pendulum.mass=1.5:2.5:3", "--jobs", "2",
              "--quiet", "--out", out])
    assert r.code == 2, r.err
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [row["status"] for row in rows] == ["ok", "error", "ok"]
    assert "pendulum.mass=2: the worker process running it was killed by SIGKILL" in rows[1]["error"]
    assert sorted(p.name for p in (out / "variants").iterdir()) == ["variant_0000.xml",
                                                                   "variant_0002.xml"]
    assert "ERROR variants/variant_0001.xml" in r.err


# --------------------------------------------------------- interrupts at many points of a run
INTERRUPTER = """\
import os, signal, sys, threading
point, argv = sys.argv[1], sys.argv[2:]
me, fired = os.getpid(), []

def fire():
    if not fired and os.getpid() == me:
        fired.append(point)
        os.kill(me, signal.SIGINT)

if point.startswith("fork-"):              # a SIGINT inside a fork hook (the parent's or a child's)
    hook = point[len("fork-"):]
    os.register_at_fork(**{hook: fire if hook != "after_in_child" else
                                 (lambda: os.kill(os.getppid(), signal.SIGINT))})
else:                                       # at the first call of a function of that name
    def profile(frame, event, arg):
        if event == "call" and frame.f_code.co_name == point:
            fire()
    sys.setprofile(profile)
    threading.setprofile(profile)
from crossval.cli import main
sys.exit(main(argv))
"""
#: where the SIGINT comes: fork hooks, then functions of a sweep from its start to its commit
#: (loading, the derivation, the pool, a finished variant, the rows, the plots, the commit)
INTERRUPT_POINTS = ["fork-before", "fork-after_in_parent", "fork-after_in_child", "load_model",
                    "prepare", "_submit", "finish", "_write", "draw_parts", "commit",
                    "_replace_files"]


@pytest.fixture(scope="module")
def previous_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("interrupted") / "sweep"
    r = call([*SWEEP, "--out", out])
    assert r.code == 0, r.err
    return out


@pytest.mark.parametrize("point", INTERRUPT_POINTS)
def test_an_interrupt_at_any_point_ends_with_130_and_leaves_the_previous_result(previous_sweep,
                                                                               point):
    out = previous_sweep
    before = snapshot(out)
    args = ["sweep", "shell_pendulum", "--set", "pendulum.mass=1.5:2:2", "--jobs", "2", "--quiet",
            "--out", out]
    r = subprocess.run([sys.executable, "-c", INTERRUPTER, point, *map(str, args)],
                        capture_output=True, text=True, timeout=300, cwd=out.parent)
    assert r.returncode == 130, (point, r.returncode, r.stderr)
    assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr
    after = snapshot(out)
    assert leftovers(out.parent) == []
    if point != "_replace_files":
        assert message(r.stderr) == "crossval: interrupted; nothing was written"
        assert after == before
    else:                 # inside the commit the signal waits for it: the new result, whole
        assert message(r.stderr) == f"crossval: interrupted after {out} was written whole"
        assert sorted(after) == sorted(before) and after["sweep.json"] != before["sweep.json"]
        assert json.loads(after[MANIFEST])["complete"] is True


def test_a_user_function_that_never_returns_is_stopped_by_the_side_timeout(tmp_path):
    """The user's to_mujoco loops for ever: stopped after --side-timeout, one line naming it
    (a worker's, --jobs 2), exit 2."""
    f = tmp_path / "hanging_system.py"
    f.write_text(HANGING)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "crossval.cli", "--systems", str(f), "run",
                        "hanging_turntable", "--jobs", "2", "--side-timeout", "3", "--quiet"],
                        capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    line = message(r.stderr)
    assert "still running after --side-timeout 3 s, in to_mujoco (" in line, line
    assert f"{f}:8)" in line and time.perf_counter() - t0 < 120


def test_ctrl_c_while_a_user_function_hangs_in_a_worker_is_one_line_and_130(tmp_path):
    """The workers ignore SIGINT (the parent stops them): no worker traceback is printed."""
    f = tmp_path / "hanging_system.py"
    f.write_text(HANGING)
    child = subprocess.Popen([sys.executable, "-m", "crossval.cli", "--systems", str(f), "run",
                              "hanging_turntable", "--jobs", "2", "--quiet"], cwd=tmp_path,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    t0 = time.perf_counter()
    try:
        while len(workers := _children(child.pid)) < 2:
            assert child.poll() is None, child.communicate()
            assert time.perf_counter() - t0 < 60, "no workers after 60 s"
            time.sleep(0.05)
        time.sleep(1.0)                          # the analytic side done, to_mujoco looping
        os.killpg(child.pid, signal.SIGINT)     # Ctrl-C in a terminal: the whole group
        r = _finish(child)
    finally:                                     # a failure here leaves no spinning process
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait()
    assert r.code == 130 and message(r.err) == "crossval: interrupted; nothing was written", r.err
    time.sleep(0.5)
    assert not any(_running(w) for w in workers)

