"""Bad MJCF input is refused with one line naming the file and the field, never simulated."""
from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

from crossval.core.errors import ModelError, SimulationError
from crossval.core.modelcheck import (INF_BOUNDS, check_finite_data, check_finite_model, load_model,
                                      nonfinite_fields)
from crossval.core.modelfile import check_confined, check_model_file, one_line

from conftest import MODELS  # noqa: E402
from privileges import open_tmpdir, unprivileged  # noqa: E402

PLANAR = MODELS / "shell_pendulum.xml"
CONTACT = MODELS / "shell_pendulum_contact.xml"
SPHERICLE = MODELS / "sphericle.xml"
ALL = sorted(MODELS.glob("*.xml")) + sorted((MODELS / "variants").glob("*.xml"))


@pytest.mark.parametrize("path", ALL, ids=[p.name for p in ALL])
def test_every_bundled_model_passes_every_check(path):
    model = load_model(path)
    assert nonfinite_fields(model) == []
    assert check_confined(path) == ()


# ----------------------------------------------------------------------------- the file
def test_missing_file_is_named(tmp_path):
    with pytest.raises(ModelError, match="file not found$"):
        check_model_file(tmp_path / "nope.xml")


def test_broken_link_is_named(tmp_path):
    (tmp_path / "m.xml").symlink_to(tmp_path / "gone.xml")
    with pytest.raises(ModelError, match="file not found .broken symbolic link"):
        check_model_file(tmp_path / "m.xml")


def test_folder_is_named_as_a_folder(tmp_path):
    with pytest.raises(ModelError, match="is a folder, not an MJCF file"):
        load_model(tmp_path)


@pytest.mark.parametrize("text,message", [("", "is empty$"), ("  \n\t\n", r"is empty \(only white")])
def test_empty_file_is_named_as_empty(tmp_path, text, message):
    (tmp_path / "m.xml").write_text(text)
    with pytest.raises(ModelError, match=message):
        load_model(tmp_path / "m.xml")


def test_unreadable_file_is_named_as_unreadable():
    """As root the check runs in a child that gave up root (see tests/privileges.py)."""
    with open_tmpdir() as d:
        f = d / "m.xml"
        f.write_text(PLANAR.read_text())
        os.chmod(f, 0o000)
        kind, message = unprivileged(lambda: check_model_file(f))
    assert kind == "ModelError" and message == f"{f}: cannot be read (Permission denied)"


# ---------------------------------------------------------------------- compiled values
# NaN and inf are written by editing one attribute of the parsed file: MuJoCo's XML writer
# drops NaN attributes and writes an inf timestep as 0, so MjSpec cannot write these files
ROLLING = ".//equality/joint[@name='rolling']"
SHELL_FLOOR = ".//contact/pair[@name='shell_floor']"


@pytest.mark.parametrize("base,xpath,attr,value,named", [
    (PLANAR, ROLLING, "solref", "nan -4000", "eq_solref[0][0] of equality 'rolling' is nan"),
    (PLANAR, ROLLING, "solimp", "0.9999 nan 0.001 0.5 2", "eq_solimp[0][1] of equality 'rolling' is nan"),
    (PLANAR, ".//actuator/motor[@name='pendulum_motor']", "gear", "nan",
     "actuator_gear[0][0] of actuator 'pendulum_motor' is nan"),
    (PLANAR, ".//joint[@name='pendulum_hinge']", "damping", "inf",
     "dof_damping[2] of joint 'pendulum_hinge' is inf"),
    (PLANAR, "./option", "timestep", "nan", "opt.timestep is nan"),
    (PLANAR, "./option", "gravity", "0 0 -inf", "opt.gravity[2] is -inf"),
    (CONTACT, SHELL_FLOOR, "friction", "inf 1", "pair_friction[0][0] of pair 'shell_floor' is inf"),
])
def test_nan_and_inf_are_named_by_field_index_and_element(xml_edited, capfd, base, xpath, attr,
                                                          value, named):
    bad = xml_edited(base, xpath, attr, value)
    # what the user wrote is named first, by element and attribute (load_model) ...
    with pytest.raises(ModelError) as err:
        load_model(bad)
    assert f"{attr}=" in str(err.value) and "not a finite number" in str(err.value)
    assert "\n" not in str(err.value)
    assert "WARNING" not in capfd.readouterr().err       # MuJoCo's own print is caught
    # ... and the compiled model is checked field by field as the second line of defence
    with pytest.raises(ModelError) as err:
        check_finite_model(mujoco.MjModel.from_xml_path(str(bad)), bad)
    msg = str(err.value)
    assert named in msg and msg.startswith(f"{bad}: non-finite value") and "\n" not in msg
    capfd.readouterr()


def test_a_nan_mujoco_replaces_silently_is_caught_by_its_warning(xml_edited, capfd):
    """MuJoCo 4.1 compiles pair friction "nan 1" as 1 (the default); only its warning tells."""
    bad = xml_edited(CONTACT, SHELL_FLOOR, "friction", "nan 1")
    assert mujoco.MjModel.from_xml_path(str(bad)).pair_friction[0, 0] == 1.0
    capfd.readouterr()
    with pytest.raises(ModelError) as err:
        load_model(bad)
    assert str(err.value) == (f"{bad}: <contact><pair name='shell_floor'> friction='nan 1' holds "
                              "a value that is not a finite number")
    assert capfd.readouterr().err == ""


def test_friction_nan_names_the_geom(xml_edited):
    bad = xml_edited(SPHERICLE, ".//geom[@name='floor']", "friction", "nan 0.05 0")
    model = mujoco.MjModel.from_xml_path(str(bad))       # compiled as MuJoCo does, unchecked
    i = int(np.flatnonzero(np.isnan(model.geom_friction[:, 0]))[0])
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i)
    with pytest.raises(ModelError, match=rf"geom_friction\[{i}\]\[0\] of geom '{name}' is nan"):
        check_finite_model(model, bad)


def test_nan_solref_freezes_the_twin_silently_and_check_finite_data_catches_it(xml_edited):
    """The reported symptom: no motion, no MuJoCo warning -- only efc_force shows the NaN."""
    bad = xml_edited(PLANAR, ROLLING, "solref", "nan -4000")
    model = mujoco.MjModel.from_xml_path(str(bad))
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.5
    mujoco.mj_step(model, data, nstep=10)
    assert not np.any(data.qpos) and not np.any(data.qacc)
    assert all(data.warning[i].number == 0 for i in range(len(data.warning)))
    with pytest.raises(SimulationError, match=r"t=0\.005 s: efc_force\[0\] \(equality 'rolling'\) = nan"):
        check_finite_data(model, data, bad)


def test_check_finite_data_names_state_and_time():
    model = load_model(PLANAR)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=4)
    check_finite_data(model, data, PLANAR)               # a healthy state passes
    data.qvel[1] = np.inf
    with pytest.raises(SimulationError, match=r"t=0\.002 s: qvel\[1\] \(joint 'shell_roll'\) = inf"):
        check_finite_data(model, data, PLANAR)


TEMPLATE = """<mujoco><worldbody><body pos="0 0 1">
  <joint name="j" type="hinge" axis="0 1 0" {joint}/><geom type="sphere" size="0.1"/>
</body></worldbody><actuator><motor name="m" joint="j" {act}/></actuator></mujoco>"""


@pytest.mark.parametrize("joint,act,ok", [
    ('range="-inf 0.5"', 'ctrlrange="-inf inf"', True),
    ('', 'forcerange="-1 inf"', True),
    ('range="inf 0.5"', '', False),             # +inf as a lower bound: no one-sided meaning
    ('', 'ctrlrange="-1 -inf"', False),
    ('damping="inf"', '', False),
])
def test_only_open_sides_of_bounds_may_be_infinite(joint, act, ok):
    try:
        model = mujoco.MjModel.from_xml_string(TEMPLATE.format(joint=joint, act=act))
    except ValueError as exc:                   # refused by MuJoCo itself: also fine
        assert not ok, exc
        return
    assert (nonfinite_fields(model) == []) is ok, nonfinite_fields(model)


def test_inf_bounds_are_real_fields_with_reasons():
    model = load_model(PLANAR)
    for field, reason in INF_BOUNDS.items():
        assert getattr(model, field).shape[1:] == (2,) and reason


# ----------------------------------------------------------------------- MuJoCo messages
@pytest.mark.parametrize("xml,kept", [
    ('<mujoco><worldbody><geom foo="1"/></worldbody></mujoco>',
     "XML Error: Schema violation: unrecognized attribute: 'foo'; Element 'geom', line 1"),
    ('<mujoco><worldbody><geom type="sphere"/></worldbody></mujoco>',
     "Error: size 0 must be positive in geom; Element name '', id 0, line 1"),
    ('<mujoco><worldbody><body><geom size="1"/></body></worldbody>',
     "XML parse error 15: XML_ERROR_PARSING at line 1"),
])
def test_one_line_folds_mujoco_messages(xml, kept):
    with pytest.raises(ValueError) as err:
        mujoco.MjModel.from_xml_string(xml)
    assert "\n" in str(err.value)                # MuJoCo's own message is multi-line
    assert one_line(str(err.value)) == kept


def test_compile_error_is_one_line_naming_the_file(xml_edited):
    # a size MuJoCo's compiler refuses: MjSpec (which compiles to write) cannot write it
    bad = xml_edited(PLANAR, ".//geom[@name='shell_surface']", "size", "-0.226")
    with pytest.raises(ModelError) as err:
        load_model(bad)
    msg = str(err.value)
    assert msg.startswith(f"{bad}: MuJoCo could not load the MJCF: Error: ") and "\n" not in msg
    assert "line" in msg


def test_xml_syntax_error_is_one_line_with_its_line(malformed):
    """``</mujoc>`` closes ``<mujoco>`` (the file is written by hand: see conftest.MALFORMED_XML)."""
    with pytest.raises(ModelError, match=r"could not load the MJCF: XML syntax error: "
                                         r"mismatched tag: line \d+, column \d+$"):
        load_model(malformed)


# --------------------------------------------------------------------- confinement
def _model(folder, body: str, name: str = "m.xml"):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(f"<mujoco>{body}<worldbody><geom size='1'/></worldbody></mujoco>")
    return folder / name


def test_include_outside_the_folder_is_refused_before_mujoco_reads_it(tmp_path):
    (tmp_path / "secret.xml").write_text("<mujoco><option timestep='nan'/></mujoco>")
    m = _model(tmp_path / "model", "<include file='../secret.xml'/>")
    with pytest.raises(ModelError) as err:
        load_model(m)
    msg = str(err.value)
    assert f"<include file='../secret.xml'> resolves to {tmp_path / 'secret.xml'}" in msg
    assert "outside the model's folder" in msg and "\n" not in msg
    assert check_confined(m, allow_outside=True) == ((tmp_path / "secret.xml").resolve(),)


def test_nested_include_and_absolute_path_outside_are_refused(tmp_path):
    (tmp_path / "x.xml").write_text("<mujoco/>")
    m = _model(tmp_path / "model", "<include file='sub/a.xml'/>")
    (tmp_path / "model" / "sub").mkdir()
    (tmp_path / "model" / "sub" / "a.xml").write_text("<mujoco><include file='../../x.xml'/></mujoco>")
    with pytest.raises(ModelError, match="include file='../../x.xml'"):
        check_confined(m)
    m2 = _model(tmp_path / "model", f"<include file='{tmp_path / 'x.xml'}'/>", "m2.xml")
    with pytest.raises(ModelError, match="outside the model's folder"):
        check_confined(m2)


def test_link_inside_the_folder_to_a_file_outside_is_refused(tmp_path):
    (tmp_path / "x.xml").write_text("<mujoco/>")
    m = _model(tmp_path / "model", "<include file='parts.xml'/>")
    (tmp_path / "model" / "parts.xml").symlink_to(tmp_path / "x.xml")
    with pytest.raises(ModelError, match="resolves to .*x.xml, outside"):
        check_confined(m)


def test_includes_and_assets_inside_are_accepted_and_listed(tmp_path):
    m = _model(tmp_path / "model", "<include file='sub/a.xml'/><compiler meshdir='meshes'/>"
                                   "<asset><mesh name='t' file='t.stl'/></asset>")
    (tmp_path / "model" / "sub").mkdir()
    (tmp_path / "model" / "sub" / "a.xml").write_text("<mujoco/>")
    (tmp_path / "model" / "meshes").mkdir()
    (tmp_path / "model" / "meshes" / "t.stl").write_bytes(b"")
    assert set(check_confined(m)) == {(tmp_path / "model" / "sub" / "a.xml").resolve(),
                                      (tmp_path / "model" / "meshes" / "t.stl").resolve()}


@pytest.mark.parametrize("body,named", [
    ("<compiler meshdir='../meshes'/>", "<compiler meshdir='../meshes'>"),
    ("<compiler assetdir='/'/>", "<compiler assetdir='/'>"),
    ("<asset><texture name='t' type='2d' file='../t.png'/></asset>", "<texture file='../t.png'>"),
    ("<asset><hfield name='h' size='1 1 1 1' file='../t.png'/></asset>", "<hfield file='../t.png'>"),
    ("<asset><texture name='c' type='cube' fileright='../t.png'/></asset>",
     "<texture fileright='../t.png'>"),
])
def test_asset_files_and_compiler_folders_outside_are_refused(tmp_path, body, named):
    (tmp_path / "t.png").write_bytes(b"")
    (tmp_path / "meshes").mkdir()
    m = _model(tmp_path / "model", body)
    with pytest.raises(ModelError, match="outside the model's folder") as err:
        check_confined(m)
    assert named in str(err.value)


def test_include_cycle_and_syntax_error_in_an_include_are_one_line(tmp_path):
    m = _model(tmp_path / "model", "<include file='a.xml'/>")
    (tmp_path / "model" / "a.xml").write_text("<mujoco><include file='a.xml'/></mujoco>")
    with pytest.raises(ModelError, match="includes itself"):
        check_confined(m)
    (tmp_path / "model" / "a.xml").write_text("<mujoco>\n<option>\n</mujoco>")
    with pytest.raises(ModelError) as err:
        check_confined(m)
    assert f"XML syntax error in {tmp_path / 'model' / 'a.xml'}: mismatched tag: line 3" in str(err.value)


def test_load_model_memo_gives_private_copies_and_sees_edits(tmp_path):
    """Loading the same bytes twice compiles once; each caller gets its own copy; an edit is seen."""
    from crossval.core import mjcf
    f = tmp_path / "m.xml"
    f.write_text('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    a = mjcf.load_model(f)
    a.opt.timestep = 0.123
    b = mjcf.load_model(f)
    assert b.opt.timestep == 0.002 and b is not a
    f.write_text('<mujoco><option timestep="0.01"/><worldbody><body><freejoint/><geom size="0.1"/>'
                 '</body></worldbody></mujoco>')
    assert mjcf.load_model(f).opt.timestep == 0.01
    f.write_text('<mujoco><option timestep="nan"/><worldbody/></mujoco>')
    with pytest.raises(ModelError):
        mjcf.load_model(f)
