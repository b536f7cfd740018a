"""Bad input, the command line (issue 10's catalogue): refused options, output paths that are
files, ``--input`` CSV files (rows, values, a BOM, overflow, FIFOs), ``--systems`` files and
names, ``--max-variants``, the step budget, FIFOs and devices as models.  The rules and
helpers: :mod:`bad_input`.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

import crossval.cli
import crossval.core.harness
import crossval.sweep

from .catalogue import (PLANAR, RUN, SWEEP, message, refused, spec_variant)


# -------------------------------------------------------- options: run, sweep, report, animate
@pytest.mark.parametrize("args,code,named", [
    (["sweep", "shell_pendulum", "--set", "pendulum.name=1:2:2"], 2, "field 'name' is not a number"),
    (["sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:2", "--set", "pendulum.mass=1:3:2"],
     2, "--set pendulum.mass is given twice"),
    (["sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:1000000"], 2, "--max-variants"),
    (["sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:2", "--set", "shell.mass=3:4:2",
      "--set", "pendulum_hinge.damping=0.1:0.2:2"], 2, "3 --set axes"),
    (["sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:2", "--scheduler", "not a url"],
     2, "--scheduler 'not a url'"),
    (["sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:2", "--scenario", "nope"], 2, "'nope'"),
    (["run", "sphericle", "--scenario", "nope"], 2, "no scenario 'nope'"),
    (["run", "no_such_robot"], 2, "'no_such_robot'"),
    (["report", "--system", "no_such_robot"], 2, "'no_such_robot'"),
    (["--systems", "missing.py", "models"], 2, "missing.py: file not found"),
    *[([*cmd, "--jobs", j], 2, f"--jobs must be at least 1, not {j}")
      for cmd in (["run", "shell_pendulum"], ["sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:2"],
                  ["report", "--system", "shell_pendulum"]) for j in ("0", "-1")],
], ids=["set-name", "set-twice", "set-huge", "three-axes", "scheduler", "sweep-scenario",
        "run-scenario", "run-system", "report-system", "systems-file",
        *[f"{c}-jobs{j}" for c in ("run", "sweep", "report") for j in ("0", "-1")]])
def test_bad_option_is_refused_at_once(cli, tmp_path, monkeypatch, args, code, named):
    monkeypatch.chdir(tmp_path)
    out = ["--out", tmp_path / "out"] if args[0] in ("sweep", "report") else []
    refused(cli(*args, *out), code, named)
    assert sorted(os.listdir(tmp_path)) == []          # nothing written, not even --out


@pytest.mark.parametrize("command", ["sweep", "report"])
@pytest.mark.parametrize("where", ["a-file", "under-a-file"])
def test_out_that_is_a_file_or_under_one_is_refused(cli, tmp_path, command, where):
    f = tmp_path / "results.txt"
    f.write_text("mine")
    out = f if where == "a-file" else f / "sub"
    args = SWEEP if command == "sweep" else ["report", "--system", "shell_pendulum", "--quiet"]
    refused(cli(*args, "--out", out), 2, out, "is not a folder")
    assert f.read_text() == "mine" and sorted(os.listdir(tmp_path)) == ["results.txt"]


@pytest.mark.parametrize("where", ["a-folder", "missing-folder"])
def test_run_json_path_is_checked_before_the_run(cli, tmp_path, where):
    (tmp_path / "cases").mkdir()
    target = tmp_path / "cases" if where == "a-folder" else tmp_path / "nowhere" / "cases.json"
    refused(cli(*RUN, "--json", target), 2, target,
            "is a folder" if where == "a-folder" else "does not exist")


def test_animate_bad_suffix_is_refused_before_the_run(cli, tmp_path):
    out = tmp_path / "clip.avi"
    refused(cli("animate", "shell_pendulum", "--scenario", "open_loop", "--out", out), 2, out, ".avi")
    assert not out.exists()


# ----------------------------------------------------------------------- --input CSV files
@pytest.mark.parametrize("system,scenario,text,named", [
    ("shell_pendulum", "open_loop", "time,pendulum_motor\n0,0.1\n0.0015,0.2\n",
     "row 3: time 0.0015 s is not on a hold-period boundary"),
    ("butterfly", "pulse", "time,frame_motor\n0,0\n0.001,0.1\n0.0025,0\n",
     "row 4: time 0.0025 s is not on a hold-period boundary"),
    ("sphericle", "straight", "time,drive_forward\n0,0.5\n", "no column for input 'drive_turn'"),
    ("shell_pendulum", "open_loop", "time,pendulum_motor\n0,0.1\n0.001,abc\n", "row 3: not a number"),
    ("shell_pendulum", None, "time,pendulum_motor\n0,0.1\n", "(--scenario)"),
], ids=["off-boundary", "off-boundary-butterfly", "missing-column", "not-a-number", "no-scenario"])
def test_input_csv_errors_name_the_file_and_row(cli, tmp_path, system, scenario, text, named):
    """Rows counted as in the file, the header being row 1 (as the not-a-number check does)."""
    f = tmp_path / "input.csv"
    f.write_text(text)
    args = ["run", system, "--quick", "--input", f] + (["--scenario", scenario] if scenario else [])
    refused(cli(*args), 2, f, named)


LONG_FIELD = "1" * 131_073                    # one character over the csv module's field limit


@pytest.mark.parametrize("text,named", [
    ("time,pendulum_motor\n0,0.1\n0.001,0.2\n0.001,0.3\n", "must increase strictly (row 4)"),
    ("time,pendulum_motor\n0,0.1\n5,0.2\n20,0\n", "row 4: time 20 s is after the end of the scenario (10 s)"),
    ("time,pendulum_motor\n0,0.1\n" + "".join(f"{10 + k * 1e-3:.3f},0\n" for k in range(1, 2001)),
     "row 3: time 10.001 s is after the end"),
    ("time,pendulum_motor\n", "a header and no data rows"),
    ("time,pendulum_motor\n0," + LONG_FIELD + "\n", "row 2: field larger than field limit"),
    ("time,pendulum_motor\n0,0\n0.5,1e300\n", "row 3, column 'pendulum_motor': 1e+300 is beyond 1e+12"),
    ("time,pendulum_motor\n0,0\n0.5,-1e13\n", "row 3, column 'pendulum_motor': -1e+13 is beyond"),
], ids=["repeated-time", "after-the-end", "many-after-the-end", "header-only", "over-long-field",
        "huge-value", "huge-negative"])
def test_input_csv_rows_and_values_are_refused_with_their_row(cli, tmp_path, text, named):
    f = tmp_path / "input.csv"
    f.write_text(text)
    line = refused(cli(*RUN, "--input", f), 2, f, named)
    assert len(line) < 400                         # an over-long field is not echoed whole


def test_input_csv_with_a_byte_order_mark_is_read(cli, tmp_path):
    """Excel's "CSV UTF-8" starts with a BOM: accepted (stopped here by an unknown scenario)."""
    from crossval.core.inputs import UserInput
    f = tmp_path / "input.csv"
    f.write_bytes("\ufefftime,pendulum_motor\n0,0.1\n0.001,0.2\n".encode("utf-8"))
    assert UserInput.read(f, {}).columns == ("pendulum_motor",)
    refused(cli("run", "shell_pendulum", "--scenario", "nope", "--input", f), 2, "no scenario 'nope'")


def test_input_value_that_overflows_the_twin_is_named_by_row_and_column(cli, tmp_path):
    """1e8 N m is under the refused magnitude but makes the twin's acceleration overflow: the
    error names the CSV's row and column, not the MJCF file."""
    f = tmp_path / "input.csv"
    f.write_text("time,pendulum_motor\n0,0\n0.5,1e8\n1,0\n")
    r = cli(*RUN, "--input", f, "--jobs", "1")
    assert r.code == 2, r.err
    line = message(r.err)
    assert line.startswith(f"crossval: error: {f}: row 3, column 'pendulum_motor': the twin became "
                           "unstable"), line
    assert "mjWARN_BAD" in line


def test_input_that_is_a_fifo_is_refused_without_reading_it(cli, tmp_path):
    f = tmp_path / "input.csv"
    os.mkfifo(f)
    refused(cli(*RUN, "--input", f), 2, f, "is a FIFO (named pipe), not a regular file")


# ------------------------------------------------------------------- --systems files and names
USER_SYSTEM = """\
from crossval.core.contract import System
from crossval.systems import register


class Mine(System):
    name = {name!r}
    title = citation = "a user's robot"
    models = ()
    required_names = {{}}

    def load(self, mjcf):
        return None

    def scenarios(self, params, quick=False):
        return {{}}

    def sides(self, params, mjcfs, scenario, quick=False):
        return []

    def comparisons(self, params, scenario, runs):
        return []


SYSTEM = register(Mine())
"""


@pytest.fixture
def registry(monkeypatch):
    """The registry as it is, restored afterwards (a test's user systems do not stay)."""
    import crossval.systems as systems
    monkeypatch.setattr(systems, "_REGISTERED", dict(systems._REGISTERED))
    yield systems
    for name in ("first_robot", "second_robot", "my_robot_system", "once_robot"):
        sys.modules.pop(name, None)


@pytest.mark.parametrize("name,named", [("shell_pendulum", "is already a bundled system's"),
                                        ("my_robot", "is already another registered system's")],
                         ids=["bundled-name", "two-files-one-name"])
def test_a_user_system_cannot_take_a_name_that_is_taken(cli, tmp_path, registry, name, named):
    first, second = tmp_path / "first_robot.py", tmp_path / "second_robot.py"
    first.write_text(USER_SYSTEM.format(name="my_robot"))
    second.write_text(USER_SYSTEM.format(name=name))
    line = refused(cli("--systems", first, "--systems", second, "models"), 2,
                   f"--systems {second}", f"system name {name!r} {named}; give yours another name")
    assert "line 25" in line or "SYSTEM = register" not in line
    assert registry.get_system("shell_pendulum").title != "a user's robot"


@pytest.mark.parametrize("text,named", [
    ("import math\nraise RuntimeError('no model here')\n", "line 2: RuntimeError: no model here"),
    ("def broken(:\n    pass\n", "line 1: SyntaxError"),
    ("import no_such_module_here\n", "line 1: ModuleNotFoundError"),
], ids=["raises", "syntax-error", "import-error"])
def test_a_systems_file_that_raises_or_does_not_parse_is_exit_2(cli, tmp_path, registry, text, named):
    f = tmp_path / "my_robot_system.py"
    f.write_text(text)
    refused(cli("--systems", f, "models"), 2, f"--systems {f}: {named}")
    assert "my_robot_system" not in sys.modules


def test_the_same_systems_file_twice_is_read_once(cli, tmp_path, registry):
    f = tmp_path / "once_robot.py"
    f.write_text(USER_SYSTEM.format(name="once_robot"))
    r = cli("--systems", f, "--systems", f, "models")
    assert r.code == 0, r.err


@pytest.mark.parametrize("n", ["0", "-5"])
def test_max_variants_below_one_is_refused(cli, tmp_path, n):
    refused(cli(*SWEEP, "--max-variants", n, "--out", tmp_path / "out"), 2,
            f"--max-variants must be at least 1, not {n}")
    assert not (tmp_path / "out").exists()



@pytest.mark.parametrize("dt,steps", [(1e-7, "1e+08"), (1e-9, "1e+10")], ids=["1e-7", "1e-9"])
def test_a_timestep_too_fine_to_be_meant_is_refused_before_it_starts(cli, tmp_path, dt, steps):
    """1e-7 s stepped for ~17 min per twin; 1e-9 s asked for 74.5 GiB and exited 4."""
    bad = spec_variant(tmp_path / "fine.xml", PLANAR, lambda s: setattr(s.option, "timestep", dt))
    line = refused(cli(*RUN, "--model", bad), 2, bad, f"takes {steps} MuJoCo steps",
                   "more than the budget of 2,000,000 per simulation", "give --max-steps")
    assert "17 times the longest bundled run" in line
    refused(cli("run", "shell_pendulum", "--model", bad, "--max-steps", "0"), 2,
            "--max-steps must be at least 1, not 0")


def test_max_steps_raises_the_budget(cli, tmp_path, monkeypatch):
    """Past the budget's check with --max-steps (the run is then stopped just after it)."""
    from crossval.core import budget
    bad = spec_variant(tmp_path / "fine.xml", PLANAR, lambda s: setattr(s.option, "timestep", 1e-4))
    monkeypatch.setattr(budget, "MAX_STEPS", 50_000)          # 10 s at 1e-4 s: 100,000 steps
    refused(cli(*RUN, "--model", bad), 2, "more than the budget of 50,000")
    def stop(*args, **kwargs):                                # planned (budget checked): stop
        raise crossval.core.errors.UsageError("stopped after the budget check")
    monkeypatch.setattr(crossval.core.harness, "run_many", stop)
    r = cli(*RUN, "--model", bad, "--max-steps", "100000")
    assert r.code == 2 and "stopped after the budget check" in r.err, r.err


@pytest.mark.parametrize("where", ["model", "include", "device"])
def test_a_fifo_as_model_or_include_is_refused_before_anything_reads_it(tmp_path, where):
    """A FIFO blocked for ever (a lookup read it before the regular-file check): a subprocess,
    so that a regression fails by its timeout instead of hanging the suite."""
    if where == "device":
        r = subprocess.run([sys.executable, "-m", "crossval.cli", *RUN, "--model", os.devnull],
                           capture_output=True, text=True, timeout=60, cwd=tmp_path)
        assert r.returncode == 2 and message(r.stderr) == (
            f"crossval: error: {os.devnull}: is a character device, not a regular file: give the "
            "MJCF file itself"), r.stderr
        return
    fifo = tmp_path / "pipe.xml"
    os.mkfifo(fifo)
    model = fifo
    if where == "include":
        model = tmp_path / "robot.xml"
        model.write_text('<mujoco model="shell_pendulum"><include file="pipe.xml"/></mujoco>')
    r = subprocess.run([sys.executable, "-m", "crossval.cli", *RUN, "--model", str(model)],
                       capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    line = message(r.stderr)
    assert "a FIFO (named pipe), not a regular file" in line and str(fifo) in line, line


