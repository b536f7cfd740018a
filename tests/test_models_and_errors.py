"""Every bundled model loads and steps cleanly; bad input fails loudly with a clear message."""
from __future__ import annotations

import json

import mujoco
import pytest

from crossval.cli import main
from crossval.core.errors import ModelError, OutsideAnalyticModel, SimulationError
from crossval.core.harness import run
from crossval.core.mjcf import check_data, load_model
from crossval.core.signals import OpenLoop, RaisedCosinePulse
from crossval.systems.shell_pendulum import SYSTEM
from crossval.systems.shell_pendulum.model import read_params
from crossval.systems.shell_pendulum.twin import ShellPendulumSim

from conftest import MODELS, spec_edits, spec_set  # noqa: E402

DEFAULT_MODEL = MODELS / "shell_pendulum.xml"
CONTACT_MODEL = MODELS / "shell_pendulum_contact.xml"

ALL_MODELS = sorted(MODELS.glob("*.xml"))


def test_models_folder_is_populated():
    assert {"shell_pendulum.xml", "shell_pendulum_contact.xml"} <= {p.name for p in ALL_MODELS}


@pytest.mark.parametrize("path", ALL_MODELS, ids=[p.name for p in ALL_MODELS])
def test_bundled_model_loads_steps_and_names_everything(path):
    model = load_model(path)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=int(round(0.2 / model.opt.timestep)))
    check_data(model, data, path)           # raises on any MuJoCo warning or NaN
    for kind, n, obj in (("body", model.nbody, mujoco.mjtObj.mjOBJ_BODY),
                         ("joint", model.njnt, mujoco.mjtObj.mjOBJ_JOINT),
                         ("actuator", model.nu, mujoco.mjtObj.mjOBJ_ACTUATOR)):
        for i in range(1 if kind == "body" else 0, n):
            assert mujoco.mj_id2name(model, obj, i), f"{path.name}: unnamed {kind} #{i}"
    assert "<option" in path.read_text() and "timestep=" in path.read_text()


def _rename(kind: str, old: str, new: str):
    return spec_set(kind, old, "name", new)


def _rolling_radius(value: float):
    """The rolling equality's polycoef: ``shell_x = value * shell_roll``."""
    def edit(spec):
        spec.equality("rolling").data[1] = value
    return edit


def _slide_after_hinge(spec):
    """The shell's slide joint deleted and added again, now after the shell's hinge."""
    old = spec.joint("shell_x")
    kept = {k: getattr(old, k) for k in ("type", "axis", "pos", "damping", "armature",
                                         "stiffness", "frictionloss", "range", "limited")}
    spec.delete(old)
    new = spec.body("shell").add_joint(name="shell_x")
    for k, v in kept.items():
        setattr(new, k, v)


def _floor_tilt(spec):
    floor = spec.geom("floor")
    floor.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
    floor.alt.euler = [0.01, 0.0, 0.0]


def _full_inertia(spec):
    """The pendulum's inertia as a full tensor with a product of inertia (diagonal cleared)."""
    pendulum = spec.body("pendulum")
    pendulum.inertia = [0.0, 0.0, 0.0]
    pendulum.fullinertia = [0.0074, 0.0074, 0.0074, 0.001, 0.0, 0.0]


def _solref(value):
    return spec_set("equality", "rolling", "solref", value)


def test_an_edit_that_changes_nothing_is_refused(edited, xml_edited):
    """A variant equal to the unedited model (or an attribute edit that misses) is no test."""
    with pytest.raises(AssertionError, match="changed no compiled field"):
        edited(DEFAULT_MODEL, spec_set("body", "pendulum", "mass", 1.795))
    with pytest.raises(AssertionError, match="already holds the edit"):
        xml_edited(DEFAULT_MODEL, ".//body[@name='pendulum']/inertial", "mass", "1.795")
    with pytest.raises(AssertionError, match="matches 0 elements"):
        xml_edited(DEFAULT_MODEL, ".//body[@name='bob']/inertial", "mass", "0")
    with pytest.raises(AssertionError, match="has no armature="):
        xml_edited(DEFAULT_MODEL, ".//joint[@name='pendulum_hinge']", "armature", "0.01")


@pytest.mark.parametrize("path", [DEFAULT_MODEL, CONTACT_MODEL], ids=["planar", "contact"])
def test_params_are_read_from_the_file(path, edited):
    variant = edited(path, spec_edits(spec_set("body", "pendulum", "mass", 2.5),
                                      spec_set("body", "pendulum", "ipos", [0.0, 0.0, -0.1])))
    p, _ = read_params(load_model(variant), variant)
    assert p.pendulum_mass == 2.5 and p.pendulum_offset == pytest.approx(0.1)
    assert p.shell_radius == 0.226


@pytest.mark.parametrize("edit,message", [
    (_rename("body", "pendulum", "bob"), "missing required body 'pendulum'"),
    (_rename("body", "shell", "ball"), "missing required body 'shell'"),
    (_rename("actuator", "pendulum_motor", "drive"), "missing required actuator 'pendulum_motor'"),
    (spec_set("joint", "pendulum_hinge", "damping", [-0.2, 0.0, 0.0]), "non-physical damping"),
    (_rolling_radius(0.226), "non-physical shell radius"),
    (_rolling_radius(-0.2), "differs from the shell sphere radius"),
], ids=["no pendulum", "no shell", "no motor", "damping", "radius sign", "radius"])
def test_bad_planar_models_fail_loudly(edited, edit, message):
    bad = edited(DEFAULT_MODEL, edit)
    with pytest.raises(ModelError) as err:
        ShellPendulumSim(load_model(bad), bad)
    assert message in str(err.value) and str(bad) in str(err.value)


# MuJoCo's compiler refuses these values, and MjSpec compiles a spec to write it: one
# attribute of the parsed file is edited instead
@pytest.mark.parametrize("xpath,attr,value,message", [
    (".//body[@name='pendulum']/inertial", "mass", "0", "mass and inertia of moving bodies"),
    (".//body[@name='pendulum']/inertial", "diaginertia", "-0.0074 0.0074 0.0074", "mass and inertia"),
    (".//geom[@name='shell_surface']", "size", "-0.226", "must be positive"),
], ids=["mass 0", "inertia", "size"])
def test_planar_models_mujoco_refuses_fail_loudly(xml_edited, xpath, attr, value, message):
    bad = xml_edited(DEFAULT_MODEL, xpath, attr, value)
    with pytest.raises(ModelError) as err:
        ShellPendulumSim(load_model(bad), bad)
    assert message in str(err.value) and str(bad) in str(err.value)


def test_malformed_planar_model_fails_loudly(malformed):
    with pytest.raises(ModelError) as err:
        ShellPendulumSim(load_model(malformed), malformed)
    assert "could not load" in str(err.value) and str(malformed) in str(err.value)


@pytest.mark.parametrize("edit,reason", [
    (spec_set("body", "pendulum", "ipos", [0.02, 0.0, -0.065]), "hang straight below"),
    (spec_set("body", "pendulum", "ipos", [0.0, 0.02, -0.065]), "off the shell's centre plane"),
    (spec_set("joint", "pendulum_hinge", "armature", 0.01), "armature"),
], ids=["x offset", "y offset", "armature"])
def test_mechanisms_outside_the_analytic_model_are_named(edited, edit, reason):
    bad = edited(DEFAULT_MODEL, edit)
    with pytest.raises(OutsideAnalyticModel, match=reason):
        read_params(load_model(bad), bad)


@pytest.mark.parametrize("edit,reason", [
    (lambda spec: setattr(spec.option, "density", 1.2), "fluid forces"),
    (spec_set("actuator", "pendulum_motor", "ctrlrange", [-0.1, 0.1]), "saturation"),
    (_slide_after_hinge, "slide joint must come before"),
    (spec_set("joint", "shell_roll", "pos", [0.0, 0.0, 0.05]), "hinge must sit at the shell centre"),
    (spec_set("equality", "rolling", "active", False), "one active equality"),
    (spec_set("body", "pendulum", "gravcomp", 1.0), "gravity compensation"),
], ids=["density", "ctrlrange", "joint order", "hinge pos", "inactive", "gravcomp"])
def test_more_mechanisms_outside_the_analytic_model(edited, edit, reason):
    bad = edited(DEFAULT_MODEL, edit)
    with pytest.raises(OutsideAnalyticModel, match=reason):
        read_params(load_model(bad), bad)


@pytest.mark.parametrize("edit,reason", [
    (_floor_tilt, "level plane"),
    (spec_set("pair", "shell_floor", "condim", 6), "condim 3"),
    (spec_set("body", "shell", "pos", [0.0, 0.0, 0.3]), "start touching the floor"),
    (_full_inertia, "principal axis"),
], ids=["tilted floor", "condim", "lifted", "product of inertia"])
def test_contact_mechanisms_outside_the_analytic_model(edited, edit, reason):
    bad = edited(CONTACT_MODEL, edit)
    with pytest.raises(OutsideAnalyticModel, match=reason):
        read_params(load_model(bad), bad)


def test_contact_position_is_a_displacement(edited):
    """A shell placed at x = 1 m still compares as travel from its start."""
    moved = edited(CONTACT_MODEL, spec_set("body", "shell", "pos", [1.0, 0.5, 0.226]))
    records = run(SYSTEM, [moved], ["open_loop"], quick=True, checks=False).records
    key = next(r for r in records if r.candidate == "mujoco_contact" and r.metric == "ball_position_max_abs_m")
    assert key.passed and key.value < 2e-8


def test_timestep_that_does_not_divide_the_hold_is_a_model_error(edited, capsys):
    bad = edited(DEFAULT_MODEL, lambda spec: setattr(spec.option, "timestep", 0.0003))
    assert main(["run", "shell_pendulum", "--model", str(bad), "--quiet"]) == 2
    assert "not a multiple of the MuJoCo timestep" in capsys.readouterr().err


def test_errors_cross_process_boundaries(edited, capsys):
    """With several processes a simulation error still ends in its clear message, exit 2."""
    import pickle
    e = pickle.loads(pickle.dumps(SimulationError("f.xml", "boom")))
    assert str(e) == "f.xml: boom"
    bad = edited(DEFAULT_MODEL, _solref([-4e9, -1.3e5]))
    assert main(["run", "shell_pendulum", "--model", str(bad), "--jobs", "2", "--quiet"]) == 2
    assert "MuJoCo warning" in capsys.readouterr().err


def test_contact_model_without_damper_is_an_error(edited):
    bad = edited(CONTACT_MODEL, _rename("actuator", "shell_rolling_damper", "damper"))
    with pytest.raises(ModelError, match="shell_rolling_damper"):
        read_params(load_model(bad), bad)


def test_unstable_simulation_is_an_error_not_a_result(edited):
    # a coupling 1000x too stiff for the step: MuJoCo blows up, the harness must say so
    bad = edited(DEFAULT_MODEL, _solref([-4e9, -1.3e5]))
    sim = ShellPendulumSim(load_model(bad), bad)
    with pytest.raises(SimulationError, match="MuJoCo warning|non-finite"):
        sim.simulate(OpenLoop({"motor_torque": RaisedCosinePulse(1.0, 5.0)}, 1e-3), 2.0)


def test_cli_run_passes_on_bundled_model(tmp_path, capsys):
    out = tmp_path / "cases.json"
    code = main(["run", "shell_pendulum", "--scenario", "open_loop", "--model", str(DEFAULT_MODEL),
                 "--json", str(out), "--quiet"])
    assert code == 0
    cases = json.loads(out.read_text())["cases"]
    keys = {"system", "scenario", "reference", "candidate", "metric", "value", "tolerance",
            "passed", "wall_s"}
    assert cases and all(keys <= set(c) for c in cases)
    assert "ok, 0 informational, 0 fail, 0 outside of" in capsys.readouterr().out


def test_cli_run_fails_when_a_threshold_fails(edited, capsys):
    """A soft rolling coupling (the MuJoCo default timeconst 0.02 s) breaks the paper's figure."""
    soft = edited(DEFAULT_MODEL, _solref([0.02, 1.0]))
    code = main(["run", "shell_pendulum", "--scenario", "open_loop", "--model", str(soft), "--quiet"])
    assert code == 1
    assert "FAIL" in capsys.readouterr().out


def test_cli_bad_model_exits_2(edited, capsys):
    bad = edited(DEFAULT_MODEL, _rename("body", "pendulum", "bob"))
    code = main(["run", "shell_pendulum", "--model", str(bad), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "missing required body 'pendulum'" in err and str(bad) in err


def test_cli_help_teaches(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert "crossval report --out" in text and "MJCF" in text
