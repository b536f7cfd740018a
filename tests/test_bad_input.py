"""The bad-input catalogue (issue 10): each fault a user tried, through the real CLI.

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
plausibility and exit statuses. Whole file: ~80 s on two cores.
"""
from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import mujoco
import pytest

import crossval.cli
import crossval.core.harness
import crossval.sweep
from crossval.cli import main
from crossval.core.mjcf import ALLOW_OUTSIDE
from crossval.core.outputs import MANIFEST, OutputFolder
from crossval.systems import get_system

from privileges import NOBODY, open_tmpdir, unprivileged  # noqa: E402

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


@pytest.fixture(autouse=True)
def _outside_files_env(monkeypatch):
    """``--allow-outside-files`` sets an environment variable for the workers: undo it."""
    monkeypatch.setenv(ALLOW_OUTSIDE, "0")


@pytest.fixture
def cli(monkeypatch, capfd):
    """``cli(*args)``: :func:`call` with the simulations counted and MuJoCo's own prints kept."""
    spy: list = []
    for owner, name in ((crossval.core.harness, "execute"), (crossval.sweep, "_execute")):
        real = getattr(owner, name)
        monkeypatch.setattr(owner, name, lambda *a, _real=real, **k: spy.append(1) or _real(*a, **k))

    def run(*args) -> Result:
        capfd.readouterr()
        r = call(args, spy)
        spy.clear()
        printed = capfd.readouterr().err            # written to fd 2 by C code (MuJoCo)
        return Result(r.code, r.out, r.err + printed, r.wall_s, r.simulated)

    return run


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


# ------------------------------------------------------------- NaN and inf in the model
@pytest.mark.parametrize("base,where,attr,index,value,named", [
    (PLANAR, ".//equality/joint[@name='rolling']", "solref", 0, "nan",
     ("<equality><joint name='rolling'>", "solref=")),
    (PLANAR, ".//equality/joint[@name='rolling']", "solimp", 0, "nan",
     ("<equality><joint name='rolling'>", "solimp=")),
    (PLANAR, ".//actuator/motor[@name='pendulum_motor']", "gear", 0, "nan",
     ("<actuator><motor name='pendulum_motor'>", "gear=")),
    (CONTACT, ".//contact/pair[@name='shell_floor']", "friction", 0, "nan",
     ("<contact><pair name='shell_floor'>", "friction=")),
    (PLANAR, ".//body[@name='pendulum']/inertial", "mass", None, "nan",
     ("<body name='pendulum'><inertial>", "mass=")),
    (PLANAR, ".//option", "timestep", None, "inf", ("<option>", "timestep=")),
], ids=["solref", "solimp", "gear", "pair-friction", "mass", "timestep-inf"])
def test_non_finite_model_value_is_named(cli, tmp_path, base, where, attr, index, value, named):
    bad = xml_variant(tmp_path / "bad.xml", base, where, attr, value, index)
    named = (named,) if isinstance(named, str) else named
    line = refused(cli(*RUN, "--model", bad), 2, bad, *named)
    assert "WARNING" not in line


def test_zero_timestep_is_a_user_error_not_an_internal_one(cli, tmp_path):
    bad = spec_variant(tmp_path / "dt0.xml", PLANAR, lambda s: setattr(s.option, "timestep", 0.0))
    refused(cli(*RUN, "--model", bad), 2, bad, "timestep")


# ------------------------------------------------------------------- the MJCF file itself
@pytest.mark.parametrize("kind,what", [("missing", "file not found"),
                                       ("folder", "is a folder, not an MJCF file"),
                                       ("syntax-error", "XML syntax error")],
                         ids=["missing", "folder", "syntax-error"])
def test_sweep_model_missing_a_folder_or_malformed_is_named(cli, tmp_path, kind, what):
    model = tmp_path / "model.xml"
    if kind == "folder":
        model.mkdir()
    elif kind == "syntax-error":               # line 4 closes the wrong tag
        model.write_text('<mujoco model="broken">\n  <worldbody>\n    <body name="shell">\n'
                         '  </worldbody>\n</mujoco>\n')
    out = tmp_path / "sweep"
    line = refused(cli(*SWEEP, "--model", model, "--out", out), 2, model, what)
    assert not out.exists() and ("line 4" in line or kind != "syntax-error")


@pytest.mark.parametrize("kind", ["folder", "empty", "unreadable"])
def test_run_model_folder_empty_or_unreadable_is_named_as_such(tmp_path, kind, cli):
    with open_tmpdir() as d:
        model = d / "model.xml"
        if kind == "folder":
            model.mkdir()
        else:
            model.write_text("" if kind == "empty" else PLANAR.read_text())
        if kind != "unreadable":
            refused(cli(*RUN, "--model", model), 2, model,
                    {"folder": "is a folder, not an MJCF file", "empty": "is empty"}[kind])
            return
        os.chmod(model, 0o000)
        cache = d / "cache"                      # the unprivileged user's own cache folder
        cache.mkdir(mode=0o700)
        if os.geteuid() == 0:
            os.chown(cache, NOBODY, NOBODY)

        def as_nobody():
            os.environ["CROSSVAL_CACHE_DIR"] = str(cache)
            r = call([*RUN, "--model", model])
            raise RuntimeError(f"{r.code}\n{r.wall_s}\n{r.err}")

        _, text = unprivileged(as_nobody)
    code, wall, err = text.split("\n", 2)
    assert code == "2" and message(err) == f"crossval: error: {model}: cannot be read (Permission denied)"
    assert float(wall) < FAST_S


def test_mujoco_multi_line_error_is_folded_into_one_line(cli, tmp_path):
    bad = xml_variant(tmp_path / "bad.xml", PLANAR, ".//equality/joint[@name='rolling']",
                      "joint1", "no_such_joint")
    line = refused(cli(*RUN, "--model", bad), 2, bad, "no_such_joint", "Element name 'rolling'")
    assert "; " in line                      # MuJoCo's two lines, joined


@pytest.mark.parametrize("system,base", [("shell_pendulum", PLANAR), ("sphericle", SPHERICLE)],
                         ids=["shell_pendulum", "sphericle"])
def test_timestep_that_does_not_divide_the_hold_period(cli, tmp_path, system, base):
    bad = spec_variant(tmp_path / "bad.xml", base, lambda s: setattr(s.option, "timestep", 3e-4))
    refused(cli("run", system, "--quick", "--model", bad), 2, bad, "hold period", "timestep")


# ------------------------------------------------------------------ includes and assets
def test_include_outside_the_folder_is_refused_unless_allowed(cli, tmp_path):
    (tmp_path / "outside.xml").write_text(mujoco.MjSpec.from_file(str(PLANAR)).to_xml())
    (tmp_path / "model").mkdir()
    main_file = tmp_path / "model" / "robot.xml"
    main_file.write_text('<mujoco model="shell_pendulum">\n  <include file="../outside.xml"/>\n'
                         '</mujoco>\n')
    refused(cli(*RUN, "--model", main_file), 2, main_file, "<include file='../outside.xml'>")
    # accepted: loaded and read, then stopped by the next check, a deliberately unknown scenario
    refused(cli("run", "shell_pendulum", "--scenario", "nope", "--model", main_file,
                "--allow-outside-files"), 2, "no scenario 'nope'")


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


# ------------------------------------------- one diagnosis for every system: contact time constant
def _pair_timeconst(spec):
    spec.pair("shell_floor").solref = [1.5 * spec.option.timestep, 1.0]


def _geoms_timeconst(spec):
    for name in ("floor", "shell_surface"):
        spec.geom(name).solref = [1.5 * spec.option.timestep, 1.0]


@pytest.mark.parametrize("system,scenario", [("shell_pendulum", "open_loop"),
                                             ("sphericle", "straight"), ("butterfly", "pulse")])
def test_contact_time_constant_below_two_timesteps_is_outside(cli, tmp_path, system, scenario):
    """solref[0] = 1.5 dt on the contact (MuJoCo would silently run 2 dt): exit 3, for each."""
    path = tmp_path / f"{system}_timeconst.xml"
    if system == "shell_pendulum":
        bad = spec_variant(path, CONTACT, _pair_timeconst)
    elif system == "sphericle":
        bad = spec_variant(path, SPHERICLE, _geoms_timeconst)
    else:        # MjSpec's 6-digit writer would fail the plates' outline check first
        bad = xml_variant(path, BUTTERFLY, ".//geom[@name='ball_geom']", "solref",
                          f"{1.5 * timestep(BUTTERFLY):g} 1")
    refused(cli("run", system, "--scenario", scenario, "--quick", "--model", bad), 3, bad,
            "time constant")


def test_butterfly_sweep_variant_survives_the_mjspec_round_trip(cli, tmp_path):
    """A valid butterfly sweep gets past building its variants (stopped by a bad --out only)."""
    taken = tmp_path / "taken"
    taken.write_text("not a folder")
    r = cli("sweep", "butterfly", "--set", "ball.mass=0.003:0.004:2", "--jobs", "1", "--quiet",
            "--out", taken)
    refused(r, 2, taken, "exists and is not a folder")


# ---------------------------------------------------------------- sweeps: outputs and rows
def _sweep_recorded(out: Path, *args) -> SimpleNamespace:
    """``crossval sweep`` into ``out`` under umask 022, recording at each progress line how
    many variant files its staging folder holds."""
    built: list[int] = []

    class Progress:                  # the CLI's progress line, recording what is built by then
        def __init__(self, quiet):
            pass

        def start(self, total, desc):
            pass

        def __call__(self, label):
            built.append(len(list(out.parent.glob(f".{out.name}.staging-*/variants/*.xml"))))

        def close(self):
            pass

    old = os.umask(0o022)
    try:
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(crossval.cli, "_Progress", Progress)
            r = call(["sweep", "shell_pendulum", "--out", out, "--jobs", "1", "--quiet", *args])
    finally:
        os.umask(old)
    return SimpleNamespace(result=r, folder=out, built=built)


@pytest.fixture(scope="module")
def partial(tmp_path_factory):
    """A sweep into a new folder whose second variant is outside the analytic model (the
    pendulum COM 0.02 m off the arm axis)."""
    out = tmp_path_factory.mktemp("partial") / "study"
    return _sweep_recorded(out, "--set", "pendulum.ipos[0]=0:0.02:2")


@pytest.fixture(scope="module")
def forced(tmp_path_factory):
    """A one-variant sweep with ``--force`` into a folder holding a user's NOTES.md and my_data/."""
    d = tmp_path_factory.mktemp("forced") / "study"
    (d / "my_data").mkdir(parents=True)
    (d / "NOTES.md").write_text("my notes\n")
    (d / "my_data" / "points.csv").write_text("1,2\n")
    user = snapshot(d)
    run = _sweep_recorded(d, "--set", "pendulum.mass=2:2:1", "--force")
    return SimpleNamespace(result=run.result, folder=d, user=user)


def test_sweep_with_one_variant_outside_completes_the_others_and_exits_3(partial):
    r, d = partial.result, partial.folder
    assert r.code == 3, r.err
    rows = json.loads((d / "sweep.json").read_text())["rows"]
    assert [row["status"] for row in rows] == ["ok", "outside"]
    bad = rows[1]
    assert bad["pendulum.ipos[0]"] == 0.02 and "pendulum COM" in bad["error"]
    assert rows[0]["passed"] and any(k.endswith("ball_position_max_abs_m") for k in rows[0])
    assert (d / "sweep.csv").is_file() and list((d / "plots").glob("*.png"))
    assert "OUTSIDE variants/variant_0001.xml: pendulum.ipos[0]=0.02" in r.err


def test_sweep_folders_get_mode_0755_under_umask_022(partial):
    d = partial.folder
    modes = [oct(p.stat().st_mode & 0o777) for p in (d, d / "plots", d / "variants")]
    assert modes == ["0o755"] * 3 and oct((d / "sweep.json").stat().st_mode & 0o777) == "0o644"


def test_sweep_streams_first_progress_before_the_last_variant_is_built(partial):
    assert partial.built == [1, 2]          # at the first progress line, one of two is built


def test_force_writes_beside_the_users_files_and_keeps_them(forced):
    assert forced.result.code == 0, forced.result.err
    after = snapshot(forced.folder)
    assert {k: after[k] for k in forced.user} == forced.user and "sweep.json" in after
    assert leftovers(forced.folder.parent) == []


@pytest.mark.parametrize("old", ["pre-manifest", "current"])
def test_sweep_into_an_old_sweep_with_notes_is_refused_and_all_kept(cli, tmp_path, forced, old):
    if old == "current":             # a finished sweep of this version, NOTES.md and my_data/ beside
        d = forced.folder
    else:                            # a sweep of the version before manifests, and the user's files
        d = tmp_path / "study"
        (d / "my_data").mkdir(parents=True)
        (d / "sweep.json").write_text('{"rows": []}')
        (d / "NOTES.md").write_text("my notes\n")
        (d / "my_data" / "points.csv").write_text("1,2\n")
    before = snapshot(d)
    refused(cli(*SWEEP, "--out", d), 2, d, "NOTES.md", "my_data")
    assert snapshot(d) == before and leftovers(d.parent) == []


def test_sweep_into_dot_with_foreign_files_deletes_nothing(cli, tmp_path, monkeypatch):
    (tmp_path / "src").mkdir()
    (tmp_path / "README.md").write_text("my project\n")
    (tmp_path / "src" / "robot.py").write_text("x = 1\n")
    before = snapshot(tmp_path)
    monkeypatch.chdir(tmp_path)
    refused(cli(*SWEEP, "--out", "."), 2, "README.md")
    assert snapshot(tmp_path) == before and leftovers(tmp_path.parent) == []


def test_sweep_out_a_symlink_to_an_old_sweep_is_refused(cli, tmp_path, partial):
    link = tmp_path / "latest"
    link.symlink_to(partial.folder, target_is_directory=True)
    before = snapshot(partial.folder)
    refused(cli(*SWEEP, "--out", link), 2, link, "symbolic link")
    assert link.is_symlink() and snapshot(partial.folder) == before


# --------------------------------------------------------- reports: signals and concurrency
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


#: an old report of another system, as ``crossval report`` leaves it (its manifest lists these)
OLD_REPORT = {"summary.json": '{"cases": []}', "report.md": "old", "index.html": "old",
              "butterfly_pulse.png": "old", "butterfly_outline.png": "old"}


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """Three report runs (subprocesses), in sequence: a shell-pendulum report over an old
    butterfly report, with a second report into the same folder started while it runs; SIGINT
    ~3 s into a report over the finished one; SIGTERM ~3 s into a report into a new folder."""
    root = tmp_path_factory.mktemp("reports")
    out = root / "report"
    with OutputFolder(out, tool="crossval report") as old:
        for name, text in OLD_REPORT.items():
            old.path(name).write_text(text)
        old.commit()
    t0 = time.perf_counter()
    first = _start(["report", "--system", "shell_pendulum", "--system", "shell_pendulum",
                    "--out", out], root)
    _staging(out, first, t0)
    second = call(["report", "--system", "butterfly", "--out", out, "--quiet"])
    first_done = _finish(first)
    after_first = snapshot(out)
    sigint = _interrupted(out, signal.SIGINT)
    after_sigint, left_sigint = snapshot(out), leftovers(root)
    sigterm = _interrupted(root / "fresh", signal.SIGTERM)
    return SimpleNamespace(out=out, first=first_done, second=second, after_first=after_first,
                           sigint=sigint, after_sigint=after_sigint, left_sigint=left_sigint,
                           sigterm=sigterm, left_sigterm=leftovers(root), root=root)


def test_second_report_into_the_same_folder_is_refused_at_once(reports):
    r = reports.second
    line = message(r.err)
    assert r.code == 2 and "another crossval run is writing this folder" in line
    assert str(reports.out) in line and r.wall_s < FAST_S


def test_first_report_completes_with_one_system_and_no_duplicated_case(reports):
    assert reports.first.code == 0, reports.first.err
    summary = json.loads(reports.after_first["summary.json"])
    assert list(summary["systems"]) == ["shell_pendulum"]
    keys = [tuple(c[k] for k in ("system", "scenario", "reference", "candidate", "metric", "model"))
            for c in summary["cases"]]
    assert len(keys) == len(set(keys)) and keys


def test_report_over_an_old_one_leaves_no_stale_file(reports):
    files = set(reports.after_first)
    stale = (set(OLD_REPORT) - COMMON) & files
    assert stale == set(), f"files of the old report left: {sorted(stale)}"
    assert COMMON <= files and json.loads(reports.after_first[MANIFEST])["complete"] is True
    summary = json.loads(reports.after_first["summary.json"])
    assert {c["system"] for c in summary["cases"]} == {"shell_pendulum"}


def test_sigint_leaves_the_previous_complete_report_and_no_staging(reports):
    r = reports.sigint
    assert r.code == 130 and message(r.err) == "crossval: interrupted; nothing was written", r.err
    assert reports.after_sigint == reports.after_first and reports.left_sigint == []


def test_sigterm_into_a_new_folder_leaves_nothing(reports):
    assert reports.sigterm.code == 128 + signal.SIGTERM, reports.sigterm.err
    assert not (reports.root / "fresh").exists() and reports.left_sigterm == []


# ------------------------------------------------------- processes: orphans, locks, dead workers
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


@pytest.mark.parametrize("length", [238, 255])
def test_an_output_folder_with_a_long_legal_name_is_written(tmp_path, length):
    """Its lock and staging names beside it would pass the 255-byte limit: they are shortened."""
    out = tmp_path / ("r" * length)
    for text in ("first", "second"):             # a new folder, then over the old one
        with OutputFolder(out, tool="crossval report") as folder:
            folder.path("summary.json").write_text(text)
            folder.commit()
    assert (out / "summary.json").read_text() == "second" and leftovers(tmp_path) == []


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


# ------------------------------------------------------------- a sweep never writes its inputs
@pytest.mark.parametrize("where", ["a-variant-of-the-sweep", "beside-in-out", "include-in-out"])
def test_a_sweep_whose_model_is_inside_its_output_folder_is_refused(cli, tmp_path, partial, where):
    d = partial.folder
    before = snapshot(d)
    if where == "a-variant-of-the-sweep":       # a sweep's own variant as the base: it was replaced
        model, out, named = d / "variants" / "variant_0000.xml", d, "--model"
    elif where == "beside-in-out":
        out = tmp_path / "study"
        out.mkdir()
        model = out / "base.xml"
        model.write_text(PLANAR.read_text())
        named = "--model"
    else:                                        # the model outside, the file it includes inside
        out = tmp_path / "study"
        (out / "parts").mkdir(parents=True)
        (out / "parts" / "robot.xml").write_text(mujoco.MjSpec.from_file(str(PLANAR)).to_xml())
        model = tmp_path / "base.xml"
        model.write_text('<mujoco model="shell_pendulum"><include file="study/parts/robot.xml"/>'
                         '</mujoco>')
        named = "the file it reads"
    refused(cli(*SWEEP, "--model", model, "--out", out, "--force"), 2, model, named,
            f"is inside the output folder {out}")
    assert snapshot(d) == before


@pytest.mark.parametrize("n", ["0", "-5"])
def test_max_variants_below_one_is_refused(cli, tmp_path, n):
    refused(cli(*SWEEP, "--max-variants", n, "--out", tmp_path / "out"), 2,
            f"--max-variants must be at least 1, not {n}")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------- budgets and hangs
TURNTABLE = Path(__file__).resolve().parents[1] / "examples" / "turntable"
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


# ------------------------------------------------------------------- physical plausibility
@pytest.mark.parametrize("where,attr,value,named", [
    (".//geom[@name='shell_surface']", "size", "1e-300", "geom 'shell_surface' size[0] = 1e-300 m"),
    (".//body[@name='pendulum']/inertial", "mass", "1e-13", "body 'pendulum' mass[0] = 1e-13 kg"),
    (".//body[@name='pendulum']/inertial", "mass", "1e13", "body 'pendulum' mass[0] = 1e+13 kg"),
], ids=["radius-1e-300", "mass-1e-13", "mass-1e13"])
def test_a_length_or_mass_outside_what_double_precision_resolves_is_named(cli, tmp_path, where,
                                                                          attr, value, named):
    """A 1e-300 m shell gave an angle tolerance of 2e+292 rad that no result could exceed."""
    bad = xml_variant(tmp_path / "bad.xml", PLANAR, where, attr, value)
    refused(cli(*RUN, "--model", bad), 2, bad, named, "from 1e-12 to 1e+12 in SI units")


def test_a_tolerance_larger_than_the_angle_it_bounds_cannot_pass(cli, tmp_path):
    """A 1e-8 m shell (plausible as a length) makes the angle figure 2e-8 m / R = 2 rad, more
    than the pendulum ever swings: that record fails and says why."""
    from crossval.systems.shell_pendulum.system import set_shell_radius
    spec = mujoco.MjSpec.from_file(str(PLANAR))
    set_shell_radius(spec, 1e-8)
    bad = tmp_path / "tiny_shell.xml"
    bad.write_text(crossval.core.mjcf.spec_to_xml(spec))
    cases = tmp_path / "cases.json"
    r = cli(*RUN, "--model", bad, "--json", cases, "--jobs", "1")
    assert r.code == 1, r.err
    rec, = [c for c in json.loads(cases.read_text())["cases"]
            if c["metric"] == "pendulum_angle_max_abs_rad" and c["reference"] == "analytic_C"]
    assert rec["tolerance"] == pytest.approx(2.0) and rec["value"] < 1e-6
    assert rec["verdict"] == "fail" and "is not below the quantity it bounds" in rec["note"]


@pytest.mark.parametrize("value", ["NaN", "nAn", "INF", "-Inf", "Infinity", "+INFINITY", "-infinity"])
def test_nan_and_infinity_in_any_letter_case_are_caught_by_the_file_scan(cli, tmp_path, value):
    """Named by the scan of the file as written (element and attribute), not by a later check."""
    bad = xml_variant(tmp_path / "bad.xml", PLANAR, ".//body[@name='pendulum']/inertial", "mass",
                      value)
    refused(cli(*RUN, "--model", bad), 2, bad,
            f"<body name='pendulum'><inertial> mass={value!r} holds a value that is not a finite "
            "number")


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


def test_a_full_disk_is_an_error_of_the_system_exit_2(cli, tmp_path, monkeypatch):
    import errno

    def full(path, data, mode):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))
    monkeypatch.setattr(crossval.core.atomic, "replace_atomically", full)
    cases = tmp_path / "cases.json"
    r = cli(*RUN, "--json", cases, "--jobs", "1")
    assert r.code == 2, r.err
    assert message(r.err) == (f"crossval: error: {cases}: No space left on device (an error of the "
                              "system crossval runs on)")
    assert not cases.exists()
