"""What the command line says: headlines before the table, a header over every column, the closing
counts of each verdict, the parameters a --model run read, a --help that lists --systems and every
scenario, a sweep that names where it writes, a refused tiny clip, whole variant descriptions, and
the report's exit status for an outside case that was not expected."""
from __future__ import annotations

import os

import pytest

from crossval.cli import main
from crossval.core.records import CaseRecord, judge

from conftest import MODELS


def _run(capsys, *args):
    code = main(list(map(str, args)))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_run_prints_headlines_a_headed_table_and_every_count(capsys):
    code, out, _ = _run(capsys, "run", "shell_pendulum", "--scenario", "open_loop", "--quick", "--quiet")
    lines = out.splitlines()
    assert code == 0 and lines[0].startswith("headlines (each scenario's whole run")
    assert "open_loop: ball position" in lines[1] and "margin" in lines[1] and "(paper)" in lines[1]
    header = lines[2].split()
    assert header == ["scenario", "reference", "candidate", "metric", "value", "unit", "tolerance", "verdict"]
    n = len(lines) - 4                                            # the table's rows
    assert lines[-1] == f"{n} ok, 0 informational, 0 fail, 0 outside of {n} cases"


def test_run_brief_and_model_echo(capsys):
    path = MODELS / "variants" / "heavy_pendulum.xml"
    code, out, _ = _run(capsys, "run", "shell_pendulum", "--scenario", "open_loop", "--quick", "--brief",
                        "--quiet", "--model", path)
    lines = out.splitlines()
    assert code == 0 and len(lines) == 4, out
    assert lines[0].startswith(f"parameters read from {path}: ") and "pendulum_mass = 5," in lines[0]
    assert "pendulum_inertia = 0.0206" in lines[0]
    assert lines[1].startswith("headlines") and "reference" not in out
    assert lines[3] == "12 ok, 0 informational, 0 fail, 0 outside of 12 cases"


def test_help_lists_systems_option_and_every_scenario(capsys):
    for args in (["--help"], ["run", "--help"]):
        with pytest.raises(SystemExit) as e:
            main(args)
        text = capsys.readouterr().out
        assert e.value.code == 0
        assert "--systems FILE.py" in text or args[0] == "run"
        for name, scenarios in (("shell_pendulum", ("open_loop", "closed_loop")),
                                ("sphericle", ("straight", "turning", "kinematic", "free_swing")),
                                ("butterfly", ("pulse", "pd_turn", "contact_loss"))):
            assert f"  {name}:" in text
            assert all(f"    {sc} (" in text for sc in scenarios)
        assert "designed to lose contact" in text and "raised-cosine pulse" in text


def test_sweep_without_out_names_where_it_writes(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, "sweep", "shell_pendulum", "--set", "pendulum.mass=1:2:2", "--scenario", "nope")
    assert code == 2 and f"no --out given: writing into {tmp_path / 'sweep'}" in err
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("size", ["10x10", "239x180", "320x100"])
def test_animate_refuses_a_frame_too_small_to_read(capsys, tmp_path, size):
    out = tmp_path / "clip.mp4"
    code, _, err = _run(capsys, "animate", "shell_pendulum", "--scenario", "open_loop", "--out", out,
                        "--size", size)
    assert code == 2 and f"--size {size}: below the smallest usable frame, 240x180" in err
    assert not out.exists()


def test_models_prints_whole_descriptions(capsys):
    code, out, _ = _run(capsys, "models")
    flat = " ".join(out.split())
    assert code == 0 and "the cart is 4x the shell mass and a longer pendulum." in flat
    assert "wheel decoration moved to the new inner surface." in flat


@pytest.mark.parametrize("expected,code", [(False, 3), (True, 0)])
def test_report_exit_status_counts_an_outside_case(capsys, tmp_path, monkeypatch, expected, code):
    """An outside case fails a report (exit 3, as run) unless its file declares it is meant to be."""
    import crossval.report as report
    from crossval.core.render import Report, Section

    outside = CaseRecord("ball", "load", "model_premise", "mjcf", "premises_left_count", 1.0, 0.0, False, 0.0,
                         "max", "COM off the arm", "variants/off.xml", True, expected)
    cases = [judge("ball", "open_loop", "analytic", "mujoco", "x_max_abs_m", 1e-9, 1e-8, 0.1), outside]

    def build(names, out_dir, **kw):
        return Report("R", [Section("ball", "Ball", "ball", "", cases, [], [], [], [], 0.1)],
                      report.environment(), 0.2, [])

    monkeypatch.setattr(report, "build", build)
    got, out, _ = _run(capsys, "report", "--system", "shell_pendulum", "--out", tmp_path / "r", "--quiet")
    assert got == code
    tail = "1 ok, 0 informational, 0 fail, 1 outside" + (" (1 as expected)" if expected else "") + " of 2 cases"
    assert tail in out
    assert ("OUTSIDE ball/load" in out) is not expected
