"""Bad input, the model file (issue 10's catalogue): NaN and inf in the model, a missing,
empty, malformed or unreadable MJCF, includes outside the folder, a contact time constant below
two timesteps, lengths and masses double precision cannot resolve, a tolerance as large as
what it bounds.  The rules and helpers: :mod:`bad_input`.
"""
from __future__ import annotations

import json
import os

import mujoco
import pytest

import crossval.cli
import crossval.core.harness
import crossval.sweep

from privileges import NOBODY, open_tmpdir, unprivileged  # noqa: E402
from .catalogue import (FAST_S, PLANAR, CONTACT, SPHERICLE, BUTTERFLY, RUN, SWEEP, call, message,
                        refused, spec_variant, xml_variant, timestep)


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


