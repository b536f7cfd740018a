"""The output folder never loses a user's file and never shows a half-written result."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from crossval.core.errors import UsageError
from crossval.core.outputs import (MANIFEST, OutputFolder, atomic_write_text,
                                   check_writable_file)

from privileges import open_tmpdir, unprivileged  # noqa: E402

TOOL = "crossval report"


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file below folder (links as their target text), by relative path."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        if p.is_symlink():
            out[rel] = b"-> " + os.readlink(p).encode()
        elif p.is_file():
            out[rel] = p.read_bytes()
    return out


def leftovers(parent: Path) -> list[str]:
    """Staging folders and lock files a run left beside its folder."""
    return sorted(p.name for p in parent.iterdir()
                  if ".staging-" in p.name or p.name.endswith(".crossval.lock"))


def write(folder: OutputFolder, files: dict[str, str]) -> None:
    for name, text in files.items():
        folder.path(name).write_text(text)


def run(path, files: dict[str, str], tool: str = TOOL, force: bool = False) -> list[str]:
    with OutputFolder(path, tool=tool, force=force) as out:
        write(out, files)
        return out.commit()


# ------------------------------------------------------------------------------ refusals
def test_a_new_folder_appears_whole_with_its_manifest(tmp_path):
    out = tmp_path / "report"
    assert run(out, {"summary.json": "{}", "plots/a.png": "A"}) == ["plots/a.png", "summary.json"]
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["files"] == ["plots/a.png", "summary.json"] and manifest["complete"]
    assert manifest["tool"] == TOOL
    assert (out / "plots" / "a.png").read_text() == "A"
    assert leftovers(tmp_path) == []


def test_foreign_file_is_refused_before_any_work_and_untouched(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "sweep.json").write_text("an old sweep, written before manifests existed")
    before = snapshot(out)
    with pytest.raises(UsageError) as err:
        OutputFolder(out).__enter__()
    msg = str(err.value)
    assert "\n" not in msg and str(out) in msg and "notes.txt" in msg and "did not write" in msg
    assert snapshot(out) == before and leftovers(tmp_path) == []


def test_force_replaces_only_own_files_and_keeps_foreign_ones(tmp_path):
    out = tmp_path / "out"
    run(out, {"summary.json": "old", "plots/a.png": "old"})
    (out / "notes.txt").write_text("mine")
    (out / "plots" / "sketch.svg").write_text("mine too")
    with pytest.raises(UsageError, match="2 entries"):
        run(out, {"summary.json": "new"})
    run(out, {"summary.json": "new"}, force=True)
    assert (out / "summary.json").read_text() == "new"
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "plots" / "sketch.svg").read_text() == "mine too"    # folder kept for it
    assert not (out / "plots" / "a.png").exists()                     # own stale file gone
    assert json.loads((out / MANIFEST).read_text())["files"] == ["summary.json"]


def test_force_never_overwrites_a_foreign_file_and_keeps_the_new_results(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("the user's own summary")
    with pytest.raises(UsageError, match="would replace entries it did not write") as err:
        run(out, {"summary.json": "new", "report.md": "new"}, force=True)
    assert (out / "summary.json").read_text() == "the user's own summary"
    assert not (out / "report.md").exists()
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("out.unsaved-")]
    assert len(kept) == 1 and str(kept[0]) in str(err.value)
    assert (kept[0] / "report.md").read_text() == "new"


def test_rewrite_removes_stale_own_files_and_emptied_subfolders(tmp_path):
    out = tmp_path / "sweep"
    run(out, {"sweep.json": "1", "plots/m1.png": "1", "plots/m2.png": "1",
              "variants/v0.xml": "1", "variants/v1.xml": "1"}, tool="crossval sweep")
    run(out, {"sweep.json": "2", "plots/m1.png": "2", "variants/v0.xml": "2"},
        tool="crossval sweep")
    assert snapshot(out) == {MANIFEST: (out / MANIFEST).read_bytes(), "plots/m1.png": b"2",
                             "sweep.json": b"2", "variants/v0.xml": b"2"}
    run(out, {"sweep.json": "3"}, tool="crossval sweep")
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "sweep.json"]


def test_a_folder_written_by_another_tool_is_foreign(tmp_path):
    out = tmp_path / "out"
    run(out, {"sweep.json": "1"}, tool="crossval sweep")
    with pytest.raises(UsageError, match="holds the output of crossval sweep"):
        run(out, {"summary.json": "1"}, tool="crossval report")
    assert (out / "sweep.json").read_text() == "1"


def test_dot_with_foreign_files_is_refused_and_nothing_is_deleted(tmp_path, monkeypatch):
    work = tmp_path / "project"
    (work / "src").mkdir(parents=True)
    (work / "src" / "main.py").write_text("print('hello')")
    (work / "README").write_text("read me")
    before = snapshot(work)
    monkeypatch.chdir(work)
    with pytest.raises(UsageError, match=r"^\.: holds 2 entries .*README, src"):
        run(".", {"summary.json": "{}"})
    assert snapshot(work) == before and leftovers(tmp_path) == []


def test_dot_holding_only_own_files_is_updated_in_place(tmp_path, monkeypatch):
    work = tmp_path / "results"
    run(work, {"summary.json": "1", "old.png": "1"})
    monkeypatch.chdir(work)
    run(".", {"summary.json": "2"})
    assert sorted(p.name for p in work.iterdir()) == [MANIFEST, "summary.json"]
    assert (work / "summary.json").read_text() == "2"


def test_a_symbolic_link_as_the_folder_is_refused_and_its_target_untouched(tmp_path):
    real = tmp_path / "old_sweep"
    run(real, {"sweep.json": "results of a day"}, tool="crossval sweep")
    link = tmp_path / "latest"
    link.symlink_to(real)
    before = snapshot(real)
    with pytest.raises(UsageError, match="is a symbolic link .*never writes or deletes through"):
        run(link, {"sweep.json": "new"}, tool="crossval sweep")
    assert snapshot(real) == before and link.is_symlink()


def test_a_symbolic_link_inside_is_foreign_and_never_followed(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "a.png").write_text("precious")
    out = tmp_path / "out"
    run(out, {"summary.json": "1", "plots/a.png": "1"})
    (out / "plots" / "a.png").unlink()
    (out / "plots").rmdir()
    (out / "plots").symlink_to(elsewhere)                 # own subfolder replaced by a link
    with pytest.raises(UsageError, match="plots"):
        run(out, {"summary.json": "2", "plots/a.png": "2"})
    with pytest.raises(UsageError, match="would replace entries it did not write: plots/a.png"):
        run(out, {"summary.json": "2", "plots/a.png": "2"}, force=True)
    assert (elsewhere / "a.png").read_text() == "precious"
    run(out, {"summary.json": "3"}, force=True)           # stale plots/a.png: not through the link
    assert (elsewhere / "a.png").read_text() == "precious" and (out / "plots").is_symlink()


@pytest.mark.parametrize("make,message", [
    (lambda p: p.write_text("x"), "exists and is not a folder"),
    (lambda p: None, None),
])
def test_path_that_is_a_file_is_refused(tmp_path, make, message):
    target = tmp_path / "out"
    make(target)
    if message:
        with pytest.raises(UsageError, match=message):
            run(target, {"a": "1"})
    else:
        run(target, {"a": "1"})
        assert (target / "a").read_text() == "1"


def test_missing_parents_are_created_and_removed_again_on_failure(tmp_path):
    deep = tmp_path / "a" / "b" / "out"
    with pytest.raises(ZeroDivisionError):
        with OutputFolder(deep) as out:
            out.path("x").write_text("1")
            1 / 0
    assert list(tmp_path.iterdir()) == []
    run(deep, {"x": "1"})
    assert (deep / "x").read_text() == "1"


def test_unwritable_parent_is_refused_before_any_work():
    with open_tmpdir() as d:
        parent = d / "readonly"
        parent.mkdir()
        os.chmod(parent, 0o555)
        kind, message = unprivileged(lambda: OutputFolder(parent / "out").__enter__())
        assert kind == "UsageError" and "cannot write into its parent folder" in message
        assert str(parent) in message and list(parent.iterdir()) == []


def test_closing_without_commit_writes_nothing(tmp_path):
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="without commit"):
        with OutputFolder(out) as folder:
            folder.path("a").write_text("1")
    assert not out.exists() and leftovers(tmp_path) == []


@pytest.mark.parametrize("name", ["../escape", "/abs", MANIFEST, "a/../../b"])
def test_names_outside_the_folder_or_reserved_are_refused(tmp_path, name):
    with OutputFolder(tmp_path / "out") as out:
        with pytest.raises(ValueError):
            out.path(name)
        out.commit()


def test_folders_get_mode_0755_under_umask_022_and_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        run(tmp_path / "new", {"plots/a.png": "1"})
        run(tmp_path / "new", {"plots/a.png": "2", "variants/v.xml": "2"})
        os.umask(0o077)
        run(tmp_path / "private", {"a": "1"})
    finally:
        os.umask(old)
    mode = lambda p: p.stat().st_mode & 0o777  # noqa: E731
    new = tmp_path / "new"
    assert (mode(new), mode(new / "plots"), mode(new / "variants")) == (0o755, 0o755, 0o755)
    assert mode(new / "plots" / "a.png") == 0o644 and mode(new / MANIFEST) == 0o644
    assert mode(tmp_path / "private") == 0o700


# ------------------------------------------------------------------------- interruptions
CHILD = textwrap.dedent("""
    import sys, time
    from crossval.core.outputs import OutputFolder
    with OutputFolder(sys.argv[1], tool="crossval report") as out:
        out.path("summary.json").write_text("new")
        out.path("plots/a.png").write_text("new")
        out.path("plots/b.png").write_text("new")
        print("ready", flush=True)
        sys.stdin.readline() if sys.argv[2] == "wait-stdin" else time.sleep(60)
        out.commit()
    print("committed", flush=True)
""")


def start_child(out: Path, mode: str = "sleep") -> subprocess.Popen:
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(out), mode], text=True,
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    line = child.stdout.readline()
    assert line == "ready\n", child.stderr.read()
    return child


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, -signal.SIGINT),
                                        (signal.SIGTERM, 128 + signal.SIGTERM)],
                         ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("previous", [True, False], ids=["over-previous", "new-folder"])
def test_interrupted_run_leaves_the_previous_result_and_no_staging(tmp_path, sig, status,
                                                                   previous):
    out = tmp_path / "report"
    if previous:
        run(out, {"summary.json": "old", "report.md": "old"})
    before = snapshot(out) if previous else None
    child = start_child(out)
    assert any(p.name.startswith(".report.staging-") for p in tmp_path.iterdir())
    child.send_signal(sig)
    child.communicate(timeout=30)
    assert child.returncode == status              # -2: Python re-raises SIGINT when it dies of it
    assert (snapshot(out) if out.exists() else None) == before
    assert leftovers(tmp_path) == []


def test_a_second_concurrent_run_is_refused_at_once(tmp_path):
    out = tmp_path / "report"
    child = start_child(out, "wait-stdin")
    try:
        t0 = time.perf_counter()
        with pytest.raises(UsageError) as err:
            run(out, {"summary.json": "second"})
        waited = time.perf_counter() - t0
        assert "another crossval run is writing this folder" in str(err.value)
        assert str(out) in str(err.value) and "\n" not in str(err.value)
        assert waited < 1.0
        assert not out.exists()                    # the refused run wrote nothing
    finally:
        out_text, err_text = child.communicate("go\n", timeout=30)
    assert child.returncode == 0 and out_text == "committed\n", err_text
    assert (out / "summary.json").read_text() == "new"
    run(out, {"summary.json": "third"})           # the lock is free again, and gone
    assert (out / "summary.json").read_text() == "third" and leftovers(tmp_path) == []


def test_a_signal_during_the_commit_acts_only_after_it(tmp_path, monkeypatch):
    out = tmp_path / "report"
    run(out, {"summary.json": "old", "a.png": "old"})
    real_replace = os.replace
    calls = []

    def replace_then_interrupt(src, dst):
        real_replace(src, dst)
        calls.append(dst)
        if len(calls) == 2:                        # after the interim manifest and one file
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(os, "replace", replace_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        run(out, {"summary.json": "new", "b.png": "new", "c.png": "new"})
    monkeypatch.undo()
    assert sorted(snapshot(out)) == [MANIFEST, "b.png", "c.png", "summary.json"]
    assert json.loads((out / MANIFEST).read_text())["complete"] is True
    assert leftovers(tmp_path) == []


def test_signal_handlers_are_restored(tmp_path):
    before = signal.getsignal(signal.SIGTERM)
    with OutputFolder(tmp_path / "out") as out:
        assert signal.getsignal(signal.SIGTERM) is not before
        out.commit()
    assert signal.getsignal(signal.SIGTERM) is before


def test_staging_of_a_killed_run_is_removed_by_the_next(tmp_path):
    out = tmp_path / "report"
    child = start_child(out)
    child.kill()                                   # SIGKILL: no cleanup possible
    child.communicate(timeout=30)
    assert leftovers(tmp_path)                     # what SIGKILL leaves ...
    run(out, {"summary.json": "1"})
    assert leftovers(tmp_path) == []               # ... the next run clears


# ------------------------------------------------------------------------- single files
def test_atomic_write_replaces_whole_and_keeps_the_mode(tmp_path):
    p = tmp_path / "cases.json"
    p.write_text("old")
    os.chmod(p, 0o600)
    atomic_write_text(p, "new")
    assert p.read_text() == "new" and (p.stat().st_mode & 0o777) == 0o600
    assert sorted(x.name for x in tmp_path.iterdir()) == ["cases.json"]


def test_check_writable_file_refuses_folder_missing_parent_and_link(tmp_path):
    with pytest.raises(UsageError, match="is a folder, not a file"):
        check_writable_file(tmp_path)
    with pytest.raises(UsageError, match="does not exist"):
        check_writable_file(tmp_path / "no" / "cases.json")
    (tmp_path / "f").write_text("")
    with pytest.raises(UsageError, match="is not a folder"):
        check_writable_file(tmp_path / "f" / "cases.json")
    (tmp_path / "link.json").symlink_to(tmp_path / "f")
    with pytest.raises(UsageError, match="symbolic link"):
        check_writable_file(tmp_path / "link.json")
    assert check_writable_file(tmp_path / "cases.json") == tmp_path / "cases.json"


def test_check_writable_file_refuses_an_unwritable_parent():
    with open_tmpdir() as d:
        os.chmod(d, 0o555)
        kind, message = unprivileged(lambda: check_writable_file(d / "cases.json"))
        assert kind == "UsageError" and "cannot write into the folder" in message
        assert "Permission denied" in message


def test_a_forced_report_into_a_sweeps_folder_keeps_every_file_of_the_sweep(tmp_path):
    """Another tool's files are foreign to this one even under --force: not counted as its
    own, never replaced or deleted (only the manifest, which names the writer, changes)."""
    out = tmp_path / "study"
    with OutputFolder(out, tool="crossval sweep") as sweep:
        for name in ("sweep.json", "sweep.csv", "plots/overview.png", "variants/variant_0000.xml"):
            sweep.path(name).write_text(f"sweep's {name}")
        sweep.commit()
    before = {k: v for k, v in snapshot(out).items() if k != MANIFEST}
    with pytest.raises(UsageError, match="it holds the output of crossval sweep"):
        OutputFolder(out, tool="crossval report").__enter__()
    with OutputFolder(out, tool="crossval report", force=True) as report:
        report.path("summary.json").write_text("report")
        assert report.commit() == ["summary.json"]
    after = snapshot(out)
    assert {k: after[k] for k in before} == before
    manifest = json.loads(after[MANIFEST])
    assert (manifest["tool"], manifest["files"]) == ("crossval report", ["summary.json"])
