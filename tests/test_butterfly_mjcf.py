"""Butterfly robot: the outline's geometry, the parameters read from the MJCF, and bad input
(each refused in one line naming the file and field).

Public contract only: ``SYSTEM`` and the public functions of ``analytic/butterfly`` and
``crossval/systems/butterfly``.
"""
from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from analytic.butterfly import reduced
from crossval.core import harness
from crossval.core.errors import ModelError, OutsideAnalyticModel, SimulationError, UsageError
from crossval.core.mjcf import check_data, load_model
from crossval.systems.butterfly import SYSTEM, build_mjcf
from crossval.systems.butterfly.mjcf_geometry import capsule_axes, centre_locus_ripple
from crossval.systems.butterfly.model import read_params
from crossval.systems.butterfly.twin import run_twin

from conftest import spec_edits, spec_set  # noqa: E402

from butterfly_common import OUT, RHO, RNG_SEED, XML  # noqa: E402
import butterfly_common  # noqa: E402

params = butterfly_common.params          # the shared fixture: SYSTEM.load of the bundled file


# ------------------------------------------------------------------------------ geometry
BETAS = np.random.default_rng(RNG_SEED).uniform(-np.pi, np.pi, 25)


def test_tangent_normal_against_finite_differences():
    h = 1e-6
    dc = (OUT.contact_point(BETAS + h) - OUT.contact_point(BETAS - h)) / (2 * h)
    t = OUT.unit_tangent(BETAS)
    n = OUT.outward_normal(BETAS)
    assert np.abs(np.linalg.norm(dc, axis=1) - OUT.outline_speed(BETAS)).max() < 1e-9
    assert np.abs(dc / np.linalg.norm(dc, axis=1)[:, None] - t).max() < 1e-9
    assert np.abs(np.sum(n * t, axis=1)).max() < 1e-15
    # outward: the normal points away from the frame centre (n . c > 0 everywhere on this outline)
    assert np.sum(n * OUT.contact_point(BETAS), axis=1).min() > 0.0
    # gamma' against a finite difference of the normal angle
    dg = (OUT.normal_angle(BETAS + h) - OUT.normal_angle(BETAS - h)) / (2 * h)
    assert np.abs(dg - OUT.dnormal_angle(BETAS)).max() < 1e-7


def test_centre_path_is_parallel_offset():
    h = 1e-6
    dp = (OUT.centre_path(BETAS + h) - OUT.centre_path(BETAS - h)) / (2 * h)
    # p' is along t with length s_p' = |c'| + rho gamma'
    assert np.abs(dp - OUT.centre_path_speed(BETAS)[:, None] * OUT.unit_tangent(BETAS)).max() < 1e-8
    # every centre-path point is exactly rho from the outline, along the normal (footpoint inverse)
    beta, dist = OUT.footpoint(OUT.centre_path(BETAS))
    assert np.abs(np.angle(np.exp(1j * (beta - BETAS)))).max() < 1e-12
    assert np.abs(dist - RHO).max() < 1e-15


@pytest.mark.parametrize("beta", [0.3, 1.0, 2.5, -2.0, 2 * np.pi])
def test_arc_lengths_against_quadrature(beta):
    sc = quad(OUT.outline_speed, 0.0, beta, epsabs=1e-14, epsrel=1e-14, limit=200)[0]
    sp = quad(OUT.centre_path_speed, 0.0, beta, epsabs=1e-14, epsrel=1e-14, limit=200)[0]
    assert abs(OUT.outline_arc_length(beta) - sc) < 1e-14
    assert abs(OUT.centre_path_arc_length(beta) - sp) < 1e-14


def test_perimeters_and_dip_curvature():
    # closed curve: the offset path is longer by exactly 2 pi rho
    assert abs(OUT.centre_path_perimeter - OUT.outline_perimeter - 2 * np.pi * RHO) < 1e-14
    assert abs(OUT.outline_perimeter - 0.7765953149) < 1e-9
    # radius of curvature in the dip: delta^2 / (delta'' - delta) at beta = 0 (concave)
    assert abs(OUT.min_concave_radius - 0.069**2 / (4 * 0.0405 - 0.069)) < 1e-5
    assert RHO < OUT.min_concave_radius                       # no cusp on the centre path


def test_model1_rolling_term_coin_rotation_and_lap():
    """Model 1's own spin expression (reduced.derive()["omega_b"]), not the geometry's arc lengths:
    on a circle (b = 0) a ball of rolling radius rho turns (a + rho)/rho times per lap relative to
    the frame (coin-rotation paradox), the outline variant a/rho; on the butterfly outline, one
    lap of model 1's spin integrates to the centre-path perimeter / rho (numpy geometry route)."""
    import sympy as sp
    from analytic.butterfly import symbolic as S
    for variant, rate in (("centre", S.a + S.rho), ("outline", S.a)):
        w = reduced.derive(variant)["omega_b"]
        circle = sp.simplify(w.subs(S.b, 0) - (S.thd + rate * S.bed / S.rho))
        assert circle == 0
    w = sp.lambdify((S.be, S.a, S.b, S.rho), reduced.derive("centre")["omega_b"].subs({S.thd: 0, S.bed: 1}))
    w_out = sp.lambdify((S.be, S.a, S.b, S.rho), reduced.derive("outline")["omega_b"].subs({S.thd: 0, S.bed: 1}))
    lap = quad(w, 0.0, 2 * np.pi, args=(0.1095, 0.0405, RHO), epsabs=1e-13, epsrel=1e-13, limit=200)[0]
    lap_out = quad(w_out, 0.0, 2 * np.pi, args=(0.1095, 0.0405, RHO), epsabs=1e-13, epsrel=1e-13, limit=200)[0]
    assert abs(lap - OUT.centre_path_perimeter / RHO) < 1e-9
    assert abs((lap - lap_out) / (2 * np.pi) - 1.0) < 1e-9          # exactly one extra turn per lap


# ------------------------------------------------------------------------------ params / MJCF
def test_params_from_mjcf(params):
    assert params.ball_mass == pytest.approx(3.0e-3, rel=1e-12)
    assert params.ball_radius == pytest.approx(0.01655, rel=1e-12)
    assert params.rho == pytest.approx(0.01084677371, rel=1e-9)
    assert params.ball_inertia == pytest.approx(5.48e-7, rel=1e-9)
    assert params.frame_inertia == pytest.approx(1.581e-3, rel=1e-9)
    assert params.gravity == pytest.approx(9.81, rel=1e-12)
    assert params.edge_error < 1e-9
    assert params.n_pieces > 1000


def test_analytic_side_is_pure_physics():
    """analytic/butterfly imports only numpy, scipy, sympy, the standard library and analytic itself."""
    allowed = {"numpy", "scipy", "sympy", "math", "functools", "dataclasses", "typing", "__future__",
               "analytic"}
    for f in sorted((Path(__file__).resolve().parents[1] / "analytic" / "butterfly").glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            assert {n.split(".")[0] for n in names} <= allowed, (f.name, names)


def test_plain_load_and_step_without_warning():
    m = mujoco.MjModel.from_xml_path(str(XML))
    d = mujoco.MjData(m)
    for name, kind in (("frame", mujoco.mjtObj.mjOBJ_BODY), ("ball", mujoco.mjtObj.mjOBJ_BODY),
                       ("frame_motor", mujoco.mjtObj.mjOBJ_ACTUATOR)):
        assert mujoco.mj_name2id(m, kind, name) >= 0
    d.ctrl[0] = 0.005
    mujoco.mj_step(m, d, nstep=500)
    check_data(m, d, XML)
    assert d.ncon >= 2                               # the ball rests on both plates
    assert abs(d.qpos[3] - (0.069 + RHO)) < 1e-6     # and sits on the centre path


def test_capsules_in_their_own_geom_group():
    """Animations hide the 3860 edge capsules by geom group and draw the outline instead."""
    m = load_model(XML)
    caps = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    assert len(caps) == 3860 and set(m.geom_group[caps]) == {build_mjcf.EDGE_GROUP}
    others = [g for g in range(m.ngeom) if g not in set(caps)]
    assert build_mjcf.EDGE_GROUP not in set(m.geom_group[others])


BAD = [
    (spec_set("body", "ball", "name", "marble"), ModelError, "body 'ball'"),
    (spec_set("actuator", "frame_motor", "name", "motor"), ModelError, "actuator 'frame_motor'"),
    (spec_set("numeric", "butterfly_contact_half_distance", "name", "half_distance"), ModelError,
     "butterfly_contact_half_distance"),
    (spec_set("numeric", "butterfly_outline", "data", [0.11, 0.0405]), ModelError, "deviate"),
    (spec_set("geom", "ball_geom", "size", [0.012, 0.0, 0.0]), ModelError, "must exceed"),
    (spec_set("joint", "frame_hinge", "axis", [0.0, 0.0, 1.0]), OutsideAnalyticModel, "axis"),
    (spec_set("joint", "frame_hinge", "damping", [-0.1, 0.0, 0.0]), ModelError, "damping"),
    (lambda spec: setattr(spec.option, "gravity", [0.5, 0.0, -9.81]), OutsideAnalyticModel, "gravity"),
    # a zero mass MuJoCo's compiler refuses (MjSpec compiles to write): one attribute of the file
    ((".//body[@name='ball']/inertial", "mass", "0"), ModelError, "mass"),
    (lambda spec: setattr(spec.option, "timestep", 7e-05), ModelError, "not a multiple"),
]


@pytest.mark.parametrize("edit, exc, words", BAD, ids=[b[2] for b in BAD])
def test_bad_input_raises_naming_the_file(edited, xml_edited, edit, exc, words):
    path = xml_edited(XML, *edit) if isinstance(edit, tuple) else edited(XML, edit)
    with pytest.raises(exc) as info:
        SYSTEM.load(path)
    assert words in str(info.value)
    assert str(path) in str(info.value)


def _edge_solref(value):
    """The ``edge`` class's solref, on the class and on every capsule of the class."""
    def edit(spec):
        spec.find_default("edge").geom.solref = value
        for geom in spec.geoms:
            if geom.classname.name == "edge":
                geom.solref = value
    return edit


def _override_solref(spec):
    """o_solref 0.1 ms, which takes effect only with the override flag: both set."""
    spec.option.o_solref = [0.0001, 1.0]
    spec.option.enableflags |= int(mujoco.mjtEnableBit.mjENBL_OVERRIDE)


@pytest.mark.parametrize("edit, words", [
    (spec_set("geom", "ball_geom", "solref", [0.00015, 1.0]),
     "geom 'ball_geom': contact time constant 0.00015 s is below"),
    (_edge_solref([0.0001, 1.0]), "geom 'front_edge_0': contact time constant 0.0001 s is below"),
    # direct stiffness/damping: time constant 2 / (dmax b) = 2 / (0.999 x 4e4) = 5.0e-5 s
    (spec_set("geom", "ball_geom", "solref", [-1e8, -4e4]),
     "geom 'ball_geom': contact time constant 5.01e-05 s is below 0.0002 s"),
    (_override_solref, "override"),
], ids=["ball", "edges", "direct", "override"])
def test_contact_time_constant_below_two_steps_is_outside(edited, edit, words):
    """Below 2 x timestep MuJoCo would silently run 2 x timestep: refused as outside the model (exit 3)."""
    path = edited(XML, edit)
    with pytest.raises(OutsideAnalyticModel) as info:
        SYSTEM.load(path)
    assert words in str(info.value) and str(path) in str(info.value)
    assert info.value.exit_status == 3


def test_contact_time_constant_at_two_smaller_steps_is_accepted(edited):
    """The bound scales with the timestep: dt = 5e-5 s with solref 2e-4 s loads."""
    assert SYSTEM.load(edited(XML, lambda spec: setattr(spec.option, "timestep", 5e-05))).friction == 1.0


def _delete_geoms(keep):
    """Delete every geom whose name ``keep`` refuses."""
    def edit(spec):
        for geom in [g for g in spec.geoms if not keep(g.name)]:
            spec.delete(geom)
    return edit


CHAIN_EDITS = {
    # five consecutive front capsules removed: a gap in the chain
    "gap": _delete_geoms(lambda name: name not in {f"front_edge_{k}" for k in range(100, 105)}),
    # the back plate removed: one plate only
    "one plate": _delete_geoms(lambda name: not name.startswith("back_edge_")),
}


@pytest.mark.parametrize("edit, words", [("gap", "not closed and contiguous"), ("one plate", "back (y < 0)")])
def test_broken_capsule_chain_raises(edited, edit, words):
    path = edited(XML, CHAIN_EDITS[edit], "edited.xml")
    with pytest.raises(ModelError, match=r"plate") as info:
        SYSTEM.load(path)
    assert words in str(info.value) and str(path) in str(info.value)


def _split_front_edge_7(spec):
    """Capsule front_edge_7 split in two at a point on the capsule-axis curve."""
    cap = spec.geom("front_edge_7")
    a, b = np.array(cap.fromto[:3]), np.array(cap.fromto[3:])
    # split point: on the capsule-axis curve (the outline offset by -r_e rho/R), at y = w
    beta, _ = OUT.footpoint((0.5 * (a + b))[[0, 2]])
    xz = OUT.centre_path(beta, offset=-5e-4 * RHO / 0.01655)
    m = np.array([xz[0], a[1], xz[1]])
    cap.fromto = np.concatenate([a, m])
    spec.body("frame").add_geom(spec.find_default("edge"), name="front_edge_7b",
                                fromto=np.concatenate([m, b]))


def test_unequal_plates_raise(edited):
    """Front plate with one capsule split in two (still closed and on the outline): not a mirror image."""
    path = edited(XML, _split_front_edge_7, "split.xml")
    with pytest.raises(ModelError, match="1931 and 1930 edge capsules"):
        SYSTEM.load(path)


def test_ball_that_cannot_collide_raises(edited):
    path = edited(XML, spec_edits(spec_set("geom", "ball_geom", "contype", 0),
                                  spec_set("geom", "ball_geom", "conaffinity", 0)))
    with pytest.raises(ModelError, match="cannot collide") as info:
        SYSTEM.load(path)
    assert str(path) in str(info.value)


def _rotate_frame(spec):
    frame = spec.body("frame")
    frame.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER
    frame.alt.euler = [0.1, 0.0, 0.0]


def test_rotated_frame_body_raises(edited):
    path = edited(XML, _rotate_frame)
    with pytest.raises(OutsideAnalyticModel, match="must not be rotated"):
        SYSTEM.load(path)


def test_excluded_contact_is_a_simulation_error(edited, params):
    """A ball that never touches the plates (here an <exclude> pair, which the loader cannot see)."""
    path = edited(XML, lambda spec: spec.add_exclude(bodyname1="frame", bodyname2="ball"))
    short = dataclasses.replace(SYSTEM.scenarios(params)["pulse"], t_final=0.01)
    with pytest.raises(SimulationError, match="touches no plate") as info:
        run_twin(str(path), params, short)                          # same parameters: only the pair differs
    assert str(path) in str(info.value)


def test_ripple_beyond_the_bracket_raises(tmp_path, params):
    """A chain so coarse (0.1 rad pieces on the lobes) that its ripple exceeds the 1e-4 m bracket."""
    path = tmp_path / "coarse.xml"
    path.write_text(build_mjcf.render(h_coarse=0.1))
    m = load_model(path)
    with pytest.raises(ModelError, match="leaves the"):
        centre_locus_ripple(m, read_params(m, path), n_samples=2000)
    with pytest.raises(ModelError, match="leaves the"):
        SYSTEM.load(path)
    assert params.n_pieces == 1930                                   # the bundled model passed SYSTEM.load


def test_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match="file not found"):
        harness.run(SYSTEM, [tmp_path / "nope.xml"], ["pulse"])


def test_unknown_scenario(params):
    with pytest.raises(UsageError, match="system butterfly has no scenario 'somersault'"):
        harness.select(SYSTEM, params, ["somersault"], quick=False)


def test_two_models_at_once_is_a_usage_error(params):
    with pytest.raises(UsageError, match="one MJCF at a time"):
        SYSTEM.combine([(XML, params), (XML, params)])


# ------------------------------------------------------------------------------ the locus in closed form
def _bisected(model, params, beta):
    """s where the distance from c + s n to the nearest axis segment reaches rho' (60 halvings
    of the 2e-4 m bracket, every segment considered)."""
    A, B, w = capsule_axes(model, params)
    reach = np.sqrt((params.ball_radius + params.edge_radius) ** 2 - w * w)
    c, n = params.outline.contact_point(beta), params.outline.outward_normal(beta)
    lo, hi = np.full(beta.size, params.rho - 1e-4), np.full(beta.size, params.rho + 1e-4)
    AB = B - A
    for _ in range(60):
        s = 0.5 * (lo + hi)
        P = c + s[:, None] * n
        t = np.clip(np.einsum("nkd,kd->nk", P[:, None, :] - A, AB) / np.sum(AB * AB, axis=1),
                    0.0, 1.0)
        d = np.linalg.norm(P[:, None, :] - (A + t[..., None] * AB), axis=-1).min(axis=1)
        lo, hi = np.where(d < reach, s, lo), np.where(d < reach, hi, s)
    return 0.5 * (lo + hi) - params.rho


def test_the_closed_form_locus_is_the_bisected_one():
    model = load_model(XML)
    params = read_params(model, XML)
    beta, ripple = centre_locus_ripple(model, params, n_samples=600)
    picked = np.arange(0, 600, 3)
    expected = _bisected(model, params, beta[picked])
    assert np.abs(expected).max() > 1e-7                     # the chords' ripple, not zero
    np.testing.assert_allclose(ripple[picked], expected, rtol=0, atol=1e-16)
