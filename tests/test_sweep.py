"""Sweeps: MjSpec variants, outputs, serial == parallel, Dask backend, and bad requests."""
from __future__ import annotations

import csv
import json

import pytest

from crossval.cli import main
from crossval.sweep import SweepError, parse_set


def test_parse_set():
    a = parse_set("pendulum.ipos[2]=-0.05:-0.1:3")
    assert (a.element, a.field, a.index) == ("pendulum", "ipos", 2)
    assert a.values == pytest.approx((-0.05, -0.075, -0.1))


@pytest.mark.parametrize("text,message", [
    ("pendulum.mass", "expected ELEMENT.FIELD=START:STOP:N"),
    ("pendulum.mass=a:2:3", "must be numbers"),
    ("pendulum.mass=1:2:x", "whole number"),
    ("pendulum.mass=1:2:0", "empty range"),
])
def test_bad_set_is_rejected(text, message):
    with pytest.raises(SweepError, match=message):
        parse_set(text)


def _sweep(tmp_path, name, *sets, jobs=1, extra=()):
    out = tmp_path / name
    args = ["sweep", "shell_pendulum", "--out", str(out), "--jobs", str(jobs), "--quiet"]
    for s in sets:
        args += ["--set", s]
    return main(args + list(extra)), out


def test_one_axis_sweep_writes_csv_json_plots_and_variants(tmp_path):
    code, out = _sweep(tmp_path, "mass", "pendulum.mass=1.5:3:2")
    assert code == 0
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["pendulum.mass"]) for r in rows] == [1.5, 3.0]
    key = "mujoco_planar_vs_analytic_C:ball_position_max_abs_m"
    assert all(float(r[key]) < 2e-8 and r["passed"] == "True" for r in rows)
    data = json.loads((out / "sweep.json").read_text())
    assert data["axes"][0]["name"] == "pendulum.mass" and len(data["rows"]) == 2
    assert (out / "plots" / f"{key.replace(':', '_')}.png").exists()
    # each variant is a real MJCF carrying its value
    import mujoco
    m = mujoco.MjModel.from_xml_path(str(out / rows[1]["variant"]))
    assert m.body("pendulum").mass[0] == 3.0


def test_parallel_sweep_equals_serial_and_grid_gives_heat_maps(tmp_path):
    sets = ("shell.radius=0.2:0.25:2", "pendulum_hinge.damping=0.15:0.25:2")
    c1, serial = _sweep(tmp_path, "serial", *sets, jobs=1)
    c2, parallel = _sweep(tmp_path, "parallel", *sets, jobs=2)
    assert c1 == c2 == 0
    a = json.loads((serial / "sweep.json").read_text())["rows"]
    b = json.loads((parallel / "sweep.json").read_text())["rows"]
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert strip(a) == strip(b) and len(a) == 4
    import mujoco
    m = mujoco.MjModel.from_xml_path(str(serial / a[3]["variant"]))
    assert m.geom("shell_surface").size[0] == 0.25 and m.eq("rolling").data[1] == -0.25


@pytest.mark.parametrize("sets,message", [
    (["nobody.mass=1:2:2"], "no body, joint, geom or actuator named 'nobody'"),
    (["pendulum.colour=1:2:2"], "has no field 'colour'"),
    (["pendulum.mass=-1:1:2"], "does not compile"),
    (["pendulum_hinge.damping=-0.5:0.1:2"], "non-physical damping"),
])
def test_bad_sweeps_exit_2_and_write_nothing(tmp_path, capsys, sets, message):
    code, out = _sweep(tmp_path, "bad", *sets)
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".sweep-*"))


def test_unreachable_scheduler_exits_2(tmp_path, capsys):
    code, out = _sweep(tmp_path, "dask", "pendulum.mass=1.5:2:2",
                       extra=("--scheduler", "tcp://127.0.0.1:9"))
    err = capsys.readouterr().err
    assert code == 2 and "cannot reach the Dask scheduler" in err and not out.exists()


def test_dask_backend_on_a_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        code, out = _sweep(tmp_path, "dask", "pendulum.mass=1.5:2:2",
                           extra=("--scheduler", cluster.scheduler_address))
    assert code == 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert len(rows) == 2 and all(r["passed"] for r in rows)
