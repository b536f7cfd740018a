"""Bad input, the outputs (issue 10's catalogue): a sweep with a variant outside, folder modes,
``--force`` beside a user's files, old sweeps and reports never deleted or half-replaced,
reports interrupted by SIGINT and SIGTERM, long folder names, a sweep whose inputs lie in its
output folder, a full disk.  The rules and helpers: :mod:`bad_input`.
"""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from types import SimpleNamespace

import mujoco
import pytest

import crossval.cli
import crossval.core.harness
import crossval.sweep
from crossval.core.outputs import MANIFEST, OutputFolder

from .catalogue import (FAST_S, PLANAR, RUN, SWEEP, COMMON, call, message, refused, snapshot,
                        leftovers, _start, _staging, _finish, _interrupted)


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


@pytest.mark.parametrize("length", [238, 255])
def test_an_output_folder_with_a_long_legal_name_is_written(tmp_path, length):
    """Its lock and staging names beside it would pass the 255-byte limit: they are shortened."""
    out = tmp_path / ("r" * length)
    for text in ("first", "second"):             # a new folder, then over the old one
        with OutputFolder(out, tool="crossval report") as folder:
            folder.path("summary.json").write_text(text)
            folder.commit()
    assert (out / "summary.json").read_text() == "second" and leftovers(tmp_path) == []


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
