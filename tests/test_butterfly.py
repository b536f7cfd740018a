"""Butterfly robot: geometry, derivation, models 1 and 2, MJCF, bad input, agreement thresholds,
premises, the traction modelling choice and the corrected 5.24-5.25 erratum.

Public contract only: ``SYSTEM``, :func:`crossval.core.harness.run` and the public functions of
``analytic/butterfly`` and ``crossval/systems/butterfly``.
Run alone with ``.venv/bin/pytest tests/test_butterfly.py -q -p no:cacheprovider``.
"""
from __future__ import annotations

import ast
import dataclasses
import pickle
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize

from analytic.butterfly import excess, reduced, sliding, thesis, traction
from analytic.butterfly.geometry import Outline
from analytic.zoh import FixedRK4, integrate_held
from crossval.core import harness
from crossval.core.errors import ModelError, OutsideAnalyticModel, SimulationError, UsageError
from crossval.core.mjcf import check_data, load_model
from crossval.core.signals import OpenLoop, SinePulse
from crossval.systems import get_system
from crossval.systems.butterfly import SYSTEM, build_mjcf
from crossval.systems.butterfly import scenarios as SC
from crossval.systems.butterfly.comparisons import lowpass, moving_average
from crossval.systems.butterfly.mjcf_geometry import capsule_axes, centre_locus_ripple
from crossval.systems.butterfly.twin import run_twin
from crossval.systems.butterfly.window import events

from conftest import spec_edits, spec_set  # noqa: E402

XML = SYSTEM.model_paths()[0]
RHO = float(np.sqrt(0.01655**2 - 0.0125**2))
OUT = Outline(0.1095, 0.0405, RHO)
RNG_SEED = 20240604
SCENARIOS = ("pulse", "pd_turn", "contact_loss")


@pytest.fixture(scope="module")
def result():
    """All three scenarios and the checks once (two forked workers), shared by the agreement tests."""
    return harness.run(SYSTEM, jobs=2, checks=True)


@pytest.fixture(scope="module")
def params(result):
    """The bundled model's parameters, as ``SYSTEM.load`` read them for the run."""
    return result.params


def _records(result, scenario):
    return {(c.reference, c.candidate, c.metric): c for c in result.scenarios[scenario].records}


def _events(result, scenario):
    res = result.scenarios[scenario]
    return events(result.params, res.scenario, res.runs)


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


def test_registry_and_contract(result):
    assert get_system("butterfly") is SYSTEM
    assert set(result.scenarios) == set(SCENARIOS)
    # every side is picklable (the harness runs them on forked processes)
    p = result.params
    for sc in SYSTEM.scenarios(p).values():
        for side in SYSTEM.sides(p, [XML], sc):
            pickle.dumps(side.run)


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
    from crossval.systems.butterfly.model import read_params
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


# ------------------------------------------------------------------------------ derivation
def _states(n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n),
                            rng.normal(0, 2, n), rng.normal(0, 3, n)])


def test_mass_matrix_against_geometric_route(params):
    """Route A: sympy Lagrangian. Route B: M = J_f e e^T + m J_P^T J_P + J_b a a^T from the numpy
    geometry (finite-difference Jacobian) and the rolling rule a = [1, s_p'/rho]."""
    mh, _ = reduced.compiled("centre")
    o, h = params.outline, 1e-6
    for th, be, _, _ in _states(20, RNG_SEED):
        def P(t, b):
            c, s = np.cos(t), np.sin(t)
            p = o.centre_path(b)
            return np.array([c * p[0] + s * p[1], -s * p[0] + c * p[1]])
        J = np.column_stack([(P(th + h, be) - P(th - h, be)) / (2 * h), (P(th, be + h) - P(th, be - h)) / (2 * h)])
        a = np.array([1.0, o.centre_path_speed(be) / params.rho])
        Mb = params.frame_inertia * np.diag([1.0, 0.0]) + params.ball_mass * J.T @ J \
            + params.ball_inertia * np.outer(a, a)
        m00, m01, m11, _, _ = mh(th, be, 0.0, 0.0, *params.vector())
        Ma = np.array([[m00, m01], [m01, m11]])
        assert np.abs(Ma - Mb).max() / np.abs(Ma).max() < 1e-8


def test_model1_accelerations_equal_model2(params):
    """Independent routes for the dynamics: reduced Lagrangian vs Newton-Euler with multipliers."""
    f1 = reduced.make_rhs(params)
    f2 = excess.make_rhs(params, alpha=0.0)
    for x in _states(20, RNG_SEED + 1):
        u = 0.01
        a1 = f1(0.0, x, u)[2:]
        x2 = excess.consistent_state(params, *x)
        a2 = f2(0.0, x2, u)[[5, 9]]
        assert np.abs(a1 - a2).max() <= 1e-9 * max(1.0, np.abs(a1).max())


def _held(rhs, x0, t_end, substeps, law=None):
    """integrate_held with RK4 (1 ms periods); ``law(k, t, x)`` or zero input."""
    law = law or (lambda k, t, x: np.zeros(1))
    X, U, _ = integrate_held(lambda t, x, u: rhs(t, x, u[0]), x0, 1e-3, int(round(t_end / 1e-3)), law,
                             FixedRK4(substeps))
    T = 1e-3 * np.arange(len(X))
    return T, X, np.append(U[:, 0], U[-1, 0])


@pytest.mark.parametrize("model", ["reduced", "excess"])
def test_energy_conserved_without_input_and_damping(params, model):
    x0 = [0.0, 0.2, 0.5, 0.0]
    if model == "reduced":
        T, X, U = _held(reduced.make_rhs(params), x0, 0.5, 2)
        E = reduced.outputs(params, T, X, U)["energy"]
    else:
        T, X, U = _held(excess.make_rhs(params), excess.consistent_state(params, *x0), 0.5, 2)
        p = params
        V = X[:, 5:]
        E = 0.5 * (p.frame_inertia * V[:, 0]**2 + p.ball_mass * (V[:, 1]**2 + V[:, 2]**2)
                   + p.ball_inertia * V[:, 3]**2) + p.ball_mass * p.gravity * X[:, 2]
    kinetic = 0.5 * params.frame_inertia * 0.5**2
    assert np.abs(E - E[0]).max() < 1e-9 * kinetic


def test_rk4_step_halving(params):
    law = OpenLoop({"frame_motor": SinePulse(0.008, 0.2)}, 1e-3)
    f = reduced.make_rhs(params)
    _, X2, _ = _held(f, [0, 0, 0, 0], 0.5, 2, lambda k, t, x: law(k, t, {}))
    _, X4, _ = _held(f, [0, 0, 0, 0], 0.5, 4, lambda k, t, x: law(k, t, {}))
    assert np.abs(X2 - X4).max() < 1e-10


def test_velocity_splits_identity(params):
    """Issue 10: v_P = rho omega_b t + theta' e_y x C (absolute spin, frame term at the contact point)
    and v_P = rho (omega_b - theta') t + theta' e_y x P (relative spin, at the centre) are both exact,
    against model 1's sympy Jacobian J q' at seeded random states; mixing them is off by rho theta' t."""
    _, out = reduced.compiled("centre")
    th, be, thd, bed = thesis.seeded_states(500, RNG_SEED + 3)
    v = np.array([[r[6] * a + r[7] * b, r[8] * a + r[9] * b]
                  for r, a, b in ((out(*s, *params.vector()), s[2], s[3]) for s in zip(th, be, thd, bed))])
    w = np.array([out(*s, *params.vector())[2] for s in zip(th, be, thd, bed)])
    s = thesis.velocity_splits(params.outline, params.rho, th, be, thd, bed)
    assert np.abs(s["omega_b"] - w).max() < 1e-12 * np.abs(w).max()      # same rolling rule as model 1
    assert np.abs(s["contact"] - v).max() < 1e-15 * max(1.0, np.abs(v).max())
    assert np.abs(s["centre"] - v).max() < 1e-15 * max(1.0, np.abs(v).max())
    # |e_y x C| = |C| = delta at the contact point: the printed magnitude delta theta' is right
    assert np.abs(np.linalg.norm(s["C"], axis=1) - params.outline.delta(be)).max() < 1e-16
    mixed = s["mixed"] - v
    assert np.abs(mixed - (params.rho * thd)[:, None] * s["t"]).max() < 1e-15
    # the printed direction [sin theta_p, cos theta_p] against e_y x C: arccos |sin beta_c|
    C = s["C"]
    perp = np.column_stack([C[:, 1], -C[:, 0]]) / np.linalg.norm(C, axis=1)[:, None]
    printed = np.column_stack([np.sin(th), np.cos(th)])
    angle = np.arccos(np.clip(np.abs(np.sum(perp * printed, axis=1)), 0, 1))
    assert np.abs(angle - thesis.eq_5_24_direction_error(th, be)).max() < 1e-7
    assert np.abs(np.cos(angle) - np.abs(np.sin(be))).max() < 1e-12


def _max_traction(mu, cap):
    """Largest T / N over the six contact-force components of the two inclined contacts, by SLSQP.

    Basis (t, n, y); contacts at r = (0, -rho, +-d); normal u = (0, rho, -+d)/R, lateral
    l = (0, d, +-rho)/R; constraints: N = 1, no out-of-plane force, no moment about t or n, cones,
    0 <= f_n <= cap. Asymmetric forces are allowed (an independent check of the symmetric derivation).
    """
    R, d = 0.01655, 0.0125
    u = [np.array([0, RHO, -d]) / R, np.array([0, RHO, d]) / R]
    lat = [np.array([0, d, RHO]) / R, np.array([0, d, -RHO]) / R]
    r = [np.array([0, -RHO, d]), np.array([0, -RHO, -d])]

    def wrench(x):
        F, M = np.zeros(3), np.zeros(3)
        for i in range(2):
            f = x[3 * i] * u[i] + x[3 * i + 1] * np.array([1.0, 0, 0]) + x[3 * i + 2] * lat[i]
            F, M = F + f, M + np.cross(r[i], f)
        return F, M
    cons = [{"type": "eq", "fun": lambda x: wrench(x)[0][1] - 1.0},
            {"type": "eq", "fun": lambda x: wrench(x)[0][2]},
            {"type": "eq", "fun": lambda x: wrench(x)[1][0]},
            {"type": "eq", "fun": lambda x: wrench(x)[1][1]}]
    for i in range(2):
        cons += [{"type": "ineq", "fun": lambda x, i=i: mu**2 * x[3 * i]**2 - x[3 * i + 1]**2 - x[3 * i + 2]**2},
                 {"type": "ineq", "fun": lambda x, i=i: x[3 * i]},
                 {"type": "ineq", "fun": lambda x, i=i: cap - x[3 * i]}]
    x0 = np.array([R / (2 * RHO), 0, 0, R / (2 * RHO), 0, 0])
    sol = minimize(lambda x: -wrench(x)[0][0], x0, constraints=cons, method="SLSQP",
                   options=dict(ftol=1e-14, maxiter=500))
    return -sol.fun


def test_traction_limits_against_the_full_statics():
    """Issue 10: mu R/rho N holds with zero lateral friction; the rigid-body bound
    mu R/rho N / sqrt(1 - (mu d/rho)^2) for mu < rho/d; no bound (jam) for mu >= rho/d."""
    R, d = 0.01655, 0.0125
    assert traction.jam_friction(R, d) == pytest.approx(0.8677418971, rel=1e-9)
    assert traction.zero_lateral_limit(1.0, R, d) == pytest.approx(R / RHO, rel=1e-14)
    for mu in (0.3, 0.5, 0.8):
        assert _max_traction(mu, 50.0) == pytest.approx(traction.rigid_body_limit(mu, R, d), rel=1e-9)
    # f_l = 0: f_n = N R / (2 rho) and |T| = 2 mu f_n = mu R/rho N
    assert 2 * 1.0 * R / (2 * RHO) == pytest.approx(traction.zero_lateral_limit(1.0, R, d), rel=1e-15)
    assert np.isinf(traction.rigid_body_limit(1.0, R, d))
    low, high = _max_traction(1.0, 50.0), _max_traction(1.0, 200.0)
    assert high > 3.5 * low > 100                           # grows with the force cap: unbounded


# ------------------------------------------------------------------------------ agreement
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_models_agree_and_constraints_hold(result, scenario):
    r = _records(result, scenario)
    assert r[("model1", "model2", "ball_position_max_abs_m")].value < SC.MODELS_M.limit
    assert r[("model1", "model2", "normal_force_max_abs_N")].value < SC.MODELS_N.limit
    assert r[("model2", "model2", "constraint_drift_max_abs_m")].value < SC.DRIFT.limit


def test_pulse_meets_the_issue_aims(result):
    r = _records(result, "pulse")
    assert _events(result, "pulse").t_window == pytest.approx(1.5)        # contact held throughout
    assert r[("model1", "mujoco", "ball_position_max_abs_m")].value <= 2e-5
    assert r[("model1", "mujoco", "normal_force_max_rel_ratio")].value <= 0.01
    failed = [k for k, c in r.items() if not c.passed]
    assert not failed


def test_every_record_passes_and_has_its_reason(result):
    bad = [(r.scenario, r.reference, r.candidate, r.metric, r.value) for r in result.records if not r.passed]
    assert not bad and not result.outside
    assert all(r.note.strip() for r in result.records if r.tolerance is not None)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_rolling_rule_centre_path_not_outline(result, scenario):
    r = _records(result, scenario)
    good = r[("rule:centre-path", "mujoco", "spin_rule_rms_rad_s")].value
    wrong = r[("rule:outline", "mujoco", "spin_rule_rms_rad_s")].value
    assert wrong > SC.WRONG_RULE.limit
    assert wrong > 20 * good
    if scenario == "pulse":
        # dynamic confirmation: model 1 with the outline-arc-length term misses MuJoCo by millimetres
        right = r[("model1", "mujoco", "ball_position_max_abs_m")].value
        off = r[("model1:outline-rule", "mujoco", "ball_position_max_abs_m")].value
        assert off > 1e-3 and off > 100 * right


@pytest.mark.parametrize("scenario", ["pd_turn", "contact_loss"])
def test_late_scenarios_position_and_angle(result, scenario):
    r = _records(result, scenario)
    assert r[("model1", "mujoco", "ball_position_max_abs_m")].passed
    assert r[("model1", "mujoco", "frame_angle_max_abs_rad")].passed
    # comparison stops before model 2's contact loss, never after
    ev = _events(result, scenario)
    assert ev.t_window < ev.t_N0


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_normal_force_within_one_percent(result, scenario):
    """The issue's 1 % aim, in every scenario, with the shared low-pass, over the window that ends
    (for every record) at the onset of the vertex-hop regime.

    The former single 10 ms box stays reported (informational): in the late scenarios it fails
    the 1 % even on the shortened window because it samples MuJoCo's crease/vertex velocity jitter."""
    r = _records(result, scenario)
    ev = _events(result, scenario)
    c = r[("model1", "mujoco", "normal_force_max_rel_ratio")]
    assert c.passed and c.value < SC.FORCE_REL.limit
    box = r[("model1", "mujoco", "normal_force_box10ms_max_rel_ratio")].value
    past = r[("model1", "mujoco", "normal_force_past_hop_onset_max_rel_ratio")]
    hops = r[("model1", "mujoco", "hop_regime_samples_count")].value
    if scenario == "pulse":
        assert hops == 0 and c.value < 1e-3 and np.isinf(ev.t_hop)
    else:
        assert ev.window_limit.startswith("vertex-hop") and ev.t_window == ev.t_hop
        assert box > SC.FORCE_REL.limit                # the old protocol still fails the aim
        assert past.tolerance is None and past.value > c.value
        assert 0 < hops < 60                           # the hop regime: the last tens of ms of rolling
        m1 = result.scenarios[scenario].runs["model1"]
        p = result.params
        x = m1["state"][:ev.n]
        v = p.outline.centre_path_speed(x[:, 1]) * x[:, 3]
        ratio = p.ball_mass * v**2 / p.vertex_arc_radius / m1["normal_force"][:ev.n]
        span = (ev.time >= ev.t_hop) & (ev.time <= ev.t_rolling)
        assert np.all(ratio[span] >= 1) and np.all(ratio[ev.time < ev.t_hop] < 1)   # once hopping, it stays
        assert r[("model1", "mujoco", "contact_gap_samples_count")].value > 0


def test_sliding_phase_reduces_to_model1(params):
    """Newton-Euler of the sliding phase with the friction set to model 1's rolling traction gives
    model 1's accelerations and normal force (independent route: Lagrangian vs free-body)."""
    f1 = reduced.make_rhs(params)
    for x in _states(10, RNG_SEED + 2):
        o = reduced.outputs(params, [0.0], x[None], [0.01])
        N, T = o["normal_force"][0], o["tangential_force"][0]
        fs = sliding.make_rhs(params, T / N / params.traction_limit, with_forces=True)
        xs = np.r_[x, x[2] + params.outline.centre_path_speed(x[1]) * x[3] / params.rho]
        d, Ns = fs(0.0, xs, 0.01)
        assert np.abs(d[2:4] - f1(0.0, x, 0.01)[2:]).max() <= 1e-10 * max(1.0, np.abs(d[2:4]).max())
        assert abs(Ns - N) < 1e-12


def _lost_contact_from(runs, t0):
    """The runs with MuJoCo's ball reported without contact from ``t0`` on (a synthetic lift-off)."""
    mj = runs["mujoco"]
    nc = np.where(mj.time >= t0, 0, mj["n_contacts"])
    return dict(runs, mujoco=dataclasses.replace(mj, diagnostics=dict(mj.diagnostics, n_contacts=nc)))


def _judged(result, scenario, runs):
    res = result.scenarios[scenario]
    cs = SYSTEM.comparisons(result.params, res.scenario, runs) + SYSTEM.premises(result.params, res.scenario, runs)
    return {(c.reference, c.candidate, c.metric): c for c in
            harness.judge_all(SYSTEM, scenario, cs, runs)}


#: judged "max" records whose quantity should stay zero (no motion to compare a tolerance with)
_STAYS_ZERO = {"constraint_drift_max_abs_m"}


def test_every_judged_max_record_is_held_against_what_it_bounds(result):
    """Each judged "max" comparison carries the magnitude of the quantity it bounds (the
    reference's motion; 1 for a relative error), far above its tolerance; the same record with
    a tolerance at that magnitude fails, saying so."""
    for scenario in SCENARIOS:
        res = result.scenarios[scenario]
        for c in SYSTEM.comparisons(result.params, res.scenario, res.runs):
            if c.tolerance.limit is None or c.tolerance.bound != "max" or c.metric in _STAYS_ZERO:
                continue
            assert c.scale is not None, (scenario, c.reference, c.candidate, c.metric)
            scale = c.scale(res.runs)
            assert np.isfinite(scale) and scale > 10 * c.tolerance.limit, (scenario, c.metric, scale)
            loose = dataclasses.replace(c, tolerance=dataclasses.replace(c.tolerance, limit=scale))
            (rec,) = harness.judge_all(SYSTEM, scenario, [loose], res.runs)
            assert not rec.passed and "not below the quantity it bounds" in rec.note


def test_window_length_is_judged(result):
    """The window cannot shrink silently: window_end_s is a judged lower bound."""
    full = {s: _records(result, s)[("model1", "mujoco", "window_end_s")] for s in SCENARIOS}
    assert full["pulse"].tolerance == pytest.approx(1.5) and full["pulse"].bound == "min"
    for s in ("pd_turn", "contact_loss"):
        assert full[s].tolerance == pytest.approx(SC.WINDOW_MIN_FRACTION * _events(result, s).t_model_end)
    assert all(c.passed for c in full.values())
    shrunk = _judged(result, "contact_loss", _lost_contact_from(result.scenarios["contact_loss"].runs, 0.05))
    assert shrunk[("model1", "mujoco", "window_end_s")].value == pytest.approx(0.05)
    assert shrunk[("model1", "mujoco", "window_end_s")].verdict == "fail"


def test_premises_are_judged_and_a_designed_loss_is_not_outside(result):
    """Contact kept, friction within the cone and rolling without slip are premise records; the
    scenarios designed to lose contact judge them only before the predicted loss."""
    keys = {("scenario_premise", src, m) for src in ("model2",) for m in
            ("normal_force_min_over_weight_ratio", "traction_over_limit_max_ratio")}
    keys |= {("scenario_premise", "mujoco", m) for m in
             ("sustained_contact_loss_samples_count", "sustained_slip_samples_count")}
    for s in SCENARIOS:
        r = _records(result, s)
        assert keys <= set(r)
        assert all(r[k].premise and r[k].verdict == "ok" for k in keys)
        ev = _events(result, s)
        assert ev.t_premise == pytest.approx(ev.t_window)          # the bundled runs: the same window
    ev = _events(result, "contact_loss")
    assert ev.t_premise < ev.t_slip_model < ev.t_N0
    assert ev.t_liftoff_mj < 0.75                                   # it does lose contact, as designed
    # a twin that loses contact inside the premise window is outside the model, not a failure
    early = _judged(result, "pulse", _lost_contact_from(result.scenarios["pulse"].runs, 0.8))
    rec = early[("scenario_premise", "mujoco", "sustained_contact_loss_samples_count")]
    assert rec.verdict == "outside" and rec.value == pytest.approx(701)


def test_traction_limit_of_the_inclined_contacts(params, result):
    """|T| <= mu R/rho N: the in-plane normal force is 2 f_n rho/R, the friction along t up to 2 mu f_n."""
    assert params.traction_limit == pytest.approx(params.friction * 0.01655 / RHO, rel=1e-12)
    ev = _events(result, "contact_loss")
    i = np.searchsorted(ev.time, ev.t_slip_model)
    assert abs(ev.T[i]) / ev.N[i] >= params.traction_limit
    assert abs(ev.T[i - 1]) / ev.N[i - 1] < params.traction_limit


def test_slip_onset_sensitivity_to_the_lateral_friction(params, result):
    """The onset is a modelling choice: with mu = 1 >= rho/d there is no rigid-body bound, so the
    latest onset is the rolling model's N = 0; the records state both and their spread."""
    for s in ("pd_turn", "contact_loss"):
        r, ev = _records(result, s), _events(result, s)
        zero = r[("traction:zero-lateral-friction", "model2", "slip_onset_s")]
        rigid = r[("traction:rigid-body-bound", "model2", "slip_onset_s")]
        assert zero.value == ev.t_slip_model and rigid.value == ev.t_N0 and "jams" in rigid.note
        assert r[("traction:rigid-body-bound", "model2", "slip_onset_spread_s")].value == pytest.approx(
            ev.t_N0 - ev.t_slip_model)
    assert _records(result, "contact_loss")[("traction:zero-lateral-friction", "model2", "slip_onset_s")].value \
        == pytest.approx(0.569)
    assert not any(k[0].startswith("traction:") for k in _records(result, "pulse"))   # never reaches it


def test_force_lowpass_response():
    """The shared low-pass: unity at DC, passes the slow force dynamics, rejects the piece-crossing
    band (250-640 Hz) two orders of magnitude better than the former 11-sample box."""
    t = np.arange(0, 0.4, 1e-3)
    mid = slice(20, -20)

    def gain(f):
        x = np.cos(2 * np.pi * f * t)
        return np.abs(lowpass(x)[mid]).max()

    assert np.allclose(lowpass(np.full(t.size, 0.7))[mid], 0.7, rtol=1e-14, atol=0)
    assert gain(2.0) > 0.99                                  # the scenarios' force changes: < 10 Hz
    assert 0.68 < gain(46.0) < 0.73                          # -3 dB at 46 Hz (the old box: 40 Hz)
    for f in (250.0, 333.3, 500.0):
        assert gain(f) < 0.01
    box = np.abs(moving_average(np.cos(2 * np.pi * 500.0 * t), 11)[mid]).max()
    assert box > 0.09                                        # 1/11 at the Nyquist frequency


def test_vertex_arc_radius_from_the_chain(params):
    """rho' = rho (1 + r_e/R) equals the in-plane distance of a ball touching a capsule end."""
    _, _, w = capsule_axes(load_model(XML), params)
    R, re = params.ball_radius, params.edge_radius
    assert params.vertex_arc_radius == pytest.approx(np.sqrt((R + re) ** 2 - w * w), rel=1e-12)
    assert params.vertex_arc_radius == pytest.approx(RHO * (1 + 5e-4 / 0.01655), rel=1e-9)


def test_quick_mode_is_a_subset_with_the_same_values(result):
    """quick=True: model 1 and MuJoCo only; the shared records carry the same numbers."""
    run = harness.run(SYSTEM, scenarios=["contact_loss"], quick=True, checks=True)
    quick = {(c.reference, c.candidate, c.metric): c for c in run.records}
    full = _records(result, "contact_loss")
    geometry = {k for k in quick if k[0] == "exact_centre_path"}
    assert {k[2] for k in geometry} == {"centre_locus_ripple_max_abs_m", "centre_locus_ripple_concave_max_abs_m"}
    model1_labelled = {k for k in quick if k[1] == "model1" or "liftoff" in k[2]}
    assert {k for k in quick if k not in model1_labelled} - geometry < set(full)
    assert not any("model2" in (k[0], k[1]) for k in quick)
    assert set(run.scenarios["contact_loss"].runs) == {"model1", "mujoco", "sliding"}
    assert all(c.passed for c in quick.values())
    for k in ("ball_position_max_abs_m", "normal_force_max_rel_ratio", "ball_spin_rms_rad_s"):
        assert quick[("model1", "mujoco", k)].value == pytest.approx(full[("model1", "mujoco", k)].value,
                                                                     rel=1e-9)
    # the lift-off bracket from model 1's forces instead of model 2's multipliers
    assert quick[("model1", "mujoco", "liftoff_time_difference_s")].value == pytest.approx(
        full[("model2", "mujoco", "liftoff_time_difference_s")].value, abs=1e-9)


def test_generator_reproduces_the_shipped_files():
    assert build_mjcf.render() == XML.read_text()
    for stem, kw in build_mjcf.VARIANTS.items():
        text = (build_mjcf.VARIANT_DIR / f"{stem}.xml").read_text()
        assert text == build_mjcf.render(**kw)
        assert "VARIANT:" in text.splitlines()[1]


def test_contact_loss_times(result):
    ev = _events(result, "contact_loss")
    assert 0.5 < ev.t_N0 < 0.7                       # model 2's normal force crosses zero
    assert ev.t_slip_model < ev.t_N0                 # friction saturates first
    # the sliding phase (kinetic friction mu R/rho N after the slip onset) reaches N = 0 earlier
    slide = result.scenarios["contact_loss"].runs["sliding"]
    assert ev.t_slip_model < ev.t_slide_N0 < ev.t_N0 and slide.meta["slip_sign_ok"]
    assert ev.t_slip_model - SC.LIFTOFF_MARGIN_S <= ev.t_liftoff_mj <= ev.t_slide_N0 + SC.LIFTOFF_MARGIN_S
    assert np.isinf(_events(result, "pulse").t_liftoff_mj)   # the pulse keeps the ball on
    assert not result.scenarios["pulse"].runs["sliding"].meta["started"]


def test_figures_and_errata(result, tmp_path, params):
    files = SYSTEM.figures(result, tmp_path)
    assert len(files) == 4
    for f in files:
        assert (tmp_path / f).stat().st_size > 10_000
    rows = result.checks.errata
    assert len(rows) == 8 and {e.verdict for e in rows} <= {"agrees", "ocr-noise", "erratum"}
    offset = next(e for e in rows if "offset constraint" in e.item)
    assert offset.verdict == "erratum" and "mm" in offset.evidence
    # issue 10: the corrected 5.24-5.25 row
    row = next(e for e in rows if "5.24-5.25" in e.item)
    assert row.verdict == "erratum" and "belongs at the contact point" in row.evidence
    assert "should be at the ball centre" not in row.evidence and "e_y x C" in row.derived
    for words in ("perpendicular to C", "inertial polar angle", "r stands where rho belongs", "5.26-5.27"):
        assert words in row.evidence
    splits = result.checks.data["velocity_splits"]
    assert max(splits["contact"], splits["centre"]) < 1e-15 and splits["mixed"] > 0.01


def test_measured_chord_ripple_matches_sagitta(params, result):
    """The capsule chain's ball-centre locus against the exact path (the checks' measurement at 8000
    angles): the measured ripple equals the chord sagitta L^2 kappa / 8 of the outline (L = |c'| h,
    h the vertex step, kappa the outline curvature): the locus is the rho' parallel of the polyline."""
    beta, ripple = result.checks.data["ripple"]
    geo = {r.metric: r.value for r in result.checks.records}
    assert geo["centre_locus_ripple_max_abs_m"] == np.abs(ripple).max()
    o = params.outline
    concave = o.dnormal_angle(beta) < 0
    # vertices on the exact curve: locus inside on convex lobes, outside in the dips
    assert ripple[~concave].max() < 1e-12 and ripple[concave].min() > -1e-10
    h = np.where(o.dnormal_angle(beta - 0.05) * o.dnormal_angle(beta + 0.05) < 0, 2e-3,
                 np.where(concave, 2e-3, 4e-3))
    sag = (o.outline_speed(beta) * h) ** 2 * np.abs(o.curvature(beta)) / 8
    lobes = ~concave & (np.abs(np.abs(beta) - np.pi / 2) < 0.5)
    assert np.abs(ripple[~concave]).max() == pytest.approx(sag[lobes].max(), rel=0.02)
    assert np.abs(ripple).max() < 2e-6


def test_report_section(result):
    """The section's prose and headlines (the case and errata tables are the core's)."""
    sec = SYSTEM.section(result)
    assert "| scenario | reference | candidate" not in sec.prose           # no case tables
    assert "/work" not in sec.prose and "/tmp" not in sec.prose and "models_xml/butterfly.xml" in sec.prose
    assert "zero lateral friction" in sec.prose and "no rigid-body bound" in sec.prose
    assert "0.569 s with zero lateral friction" in sec.prose
    assert [h.scenario for h in sec.headlines] == list(SCENARIOS)
    assert all(np.isfinite(h.value) and h.anchor.startswith("our aim") and h.anchor_kind == "aim"
               and h.whole_run and h.window_s == (0.0, result.scenarios[h.scenario].scenario.t_final)
               for h in sec.headlines)
    heads = {h.scenario: h for h in sec.headlines}
    pulse_pos = _records(result, "pulse")[("model1", "mujoco", "ball_position_whole_run_max_abs_m")]
    assert heads["pulse"].value == pulse_pos.value and heads["pulse"].met and pulse_pos.passed
    for name in ("pd_turn", "contact_loss"):      # the raw force misses the 1 % aim: shown, not hidden
        raw = _records(result, name)[("model1", "mujoco", "normal_force_whole_run_raw_max_rel_ratio")]
        assert heads[name].value == raw.value and heads[name].tolerance == SC.FORCE_REL.limit
        assert heads[name].met is False and heads[name].margin > 10 and f"{name}: " in sec.prose
    assert "misses" in sec.prose and "issue" not in sec.prose
    metrics = {(c.scenario, c.metric) for c in result.records}
    assert ("geometry", "centre_locus_ripple_max_abs_m") in metrics
    assert ("contact_loss", "liftoff_after_slip_onset_s") in metrics
    assert all(c.metric.endswith(("_m", "_rad", "_rad_s", "_m_s", "_N", "_s", "_ratio", "_count"))
               for c in result.records)
    # unjudged records are informational, judged ones pass
    cl, pulse = _records(result, "contact_loss"), _records(result, "pulse")
    assert cl[("model1", "mujoco", "hop_regime_samples_count")].verdict == "info"
    assert pulse[("model1", "mujoco", "ball_position_max_abs_m")].verdict == "ok"


def test_animation_spec(result):
    """The ghost is model 1 put into the twin's qpos (the capsules hidden by their group, the outline
    drawn as lines): both start at the same rest state, and stay within the agreement figures."""
    spec = SYSTEM.animation(result, SYSTEM.animated_scenario)
    assert spec.twin_qpos.shape == spec.ghost_qpos.shape == (len(spec.times), spec.model.nq)
    d = np.abs(spec.ghost_qpos - spec.twin_qpos)
    assert d[0].max() == 0.0                                   # both at rest in the upper dip
    assert d[:, 0].max() < SC.THETA.limit and d[:, 1:4].max() < SC.POSITION.limit
    assert d[:, 4:].max() < 2e-3                               # ball orientation: spin by the rolling rule
    assert spec.options["hide_geom_groups"] == (build_mjcf.EDGE_GROUP,) and spec.options["ghost_bodies"] == ("ball",)
    lines = spec.options["extra_lines"](mujoco.MjData(spec.model))
    assert len(lines) == 2 and all(ln.shape[1] == 3 for ln in lines)
    # the first frame: ghost and twin ball coincide, and the ghost's outline is seen on the twin
    from crossval.core.animate import FrameRenderer
    with FrameRenderer(spec.model, width=240, height=180, **spec.options) as fr:
        rgb = fr.render(spec.twin_qpos[0], spec.ghost_qpos[0]).copy()
        ball = fr.ghost_mask(spec.twin_qpos[0])
    colour = np.round(np.asarray(spec.options["ghost_rgba"][:3]) * 255)
    ghost = np.abs(rgb.astype(int) - colour).max(-1) <= 3
    near = ball.copy()
    for axis in (0, 1):
        for k in (-2, -1, 1, 2):
            near |= np.roll(ball, k, axis)
    assert ghost.sum() > 20 and (ghost & near).sum() == ghost.sum()


def test_user_input_by_actuator_name(result):
    """A user's input file may name the frame motor by actuator: the held pulse samples, given as such a
    file, reproduce the bundled pulse's model 1 run bit for bit."""
    from crossval.core.inputs import with_input
    from crossval.systems.butterfly.runs import run_model1
    pulse = result.scenarios["pulse"]
    u = pulse.runs["model1"].inputs["motor_torque"]
    times = pulse.scenario.hold_period * np.arange(len(u))
    user = with_input(pulse.scenario, times, u[:, None], ["frame_motor"], SYSTEM.actuator_channels)
    assert user.law().names == ("motor_torque",)
    np.testing.assert_array_equal(run_model1(result.params, user)["state"], pulse.runs["model1"]["state"])


# ------------------------------------------------------------------------------ backends and the cache
# (issue 12) the derived functions come from the disk cache of analytic.held.codegen; models 1 and 2
# run compiled by default, the Python right-hand sides stay available as backend="python".
def _backend_pair(run, params, scenario, *args):
    from analytic.butterfly.simulate import BACKENDS
    assert BACKENDS == ("compiled", "python")
    py = run(params, scenario, *args, backend="python")
    nb = run(params, scenario, *args, backend="compiled")
    assert nb.meta["backend"] == "compiled" and "compiled" in nb.meta["integrator"]
    assert py.meta["backend"] == "python" and py.meta["integrator"] == "RK4, 2 steps per period"
    return py, nb


@pytest.mark.parametrize("model, scenario", [("model1", "pd_turn"), ("model1", "contact_loss"),
                                             ("model2", "contact_loss")])
def test_compiled_backend_equals_python_backend(params, model, scenario):
    """Same equations, same RK4 (2 steps per 1 ms period): the compiled and the Python backends differ
    by rounding only. Measured: states <= 2e-13, ball position <= 2e-16 m, forces <= 8e-15 N, drift
    <= 1.4e-16 m (model 2, contact_loss). Bounds: states 1e-11, position 1e-14 m (1e-5 of MODELS_M),
    forces 1e-12 N (1e-6 of MODELS_N), drift 1e-14 m. pd_turn runs the PD law period by period
    (PeriodIntegrator), contact_loss samples its open-loop law first (one compiled call)."""
    from crossval.systems.butterfly.runs import run_model1, run_model2
    sc = SYSTEM.scenarios(params)[scenario]
    py, nb = _backend_pair(run_model1 if model == "model1" else run_model2, params, sc)
    assert py.time.shape == nb.time.shape and len(py.time) == sc.periods + 1
    np.testing.assert_array_equal(py.inputs["motor_torque"], nb.inputs["motor_torque"])
    assert np.abs(py["state"] - nb["state"]).max() <= 1e-11
    assert np.abs(py["ball_xz"] - nb["ball_xz"]).max() <= 1e-14
    for k in ("normal_force", "tangential_force"):
        assert np.abs(py[k] - nb[k]).max() <= 1e-12
    if model == "model2":
        drift = py.diagnostics["constraint_drift"] - nb.diagnostics["constraint_drift"]
        assert np.abs(drift).max() <= 1e-14
    else:
        assert np.abs(py["spin"] - nb["spin"]).max() <= 1e-11
        assert np.abs(py["mean_normal_force"] - nb["mean_normal_force"]).max() <= 1e-12
    with pytest.raises(ValueError, match="backend"):
        run_model1(params, sc, backend="fortran")


def test_outline_variant_backends_agree(params):
    from crossval.systems.butterfly.runs import run_model1
    py, nb = _backend_pair(run_model1, params, SYSTEM.scenarios(params)["pulse"], "outline")
    assert np.abs(py["state"] - nb["state"]).max() <= 1e-11
    assert np.abs(py["ball_xz"] - nb["ball_xz"]).max() <= 1e-14


def test_cached_functions_are_the_lambdified_derivation(params):
    """The plain-Python functions served from the cache give exactly what lambdify of today's
    derivation gives, at seeded random states (a stale file would not)."""
    import sympy as sp
    from analytic.butterfly import symbolic as S
    mh, out = reduced.compiled("centre")
    M, o = reduced.output_exprs("centre")
    args = (S.th, S.be, S.thd, S.bed) + S.PARAMS
    f_mh, f_out = (sp.lambdify(args, e, modules="math", cse=True) for e in (M, o))
    G, Gd, P = excess.compiled()
    d = excess.derive()
    a2 = tuple(d["q"]) + tuple(d["qd"]) + S.PARAMS
    f_G, f_Gd = (sp.lambdify(a2, list(d[k]), modules="math", cse=True) for k in ("G", "Gdqd"))
    f_P = sp.lambdify((S.th, S.be) + S.PARAMS, [d["P"][0], d["P"][1], d["n_world"][0], d["n_world"][1]],
                      modules="math", cse=True)
    rng = np.random.default_rng(RNG_SEED + 7)
    pv = params.vector()
    for x in _states(5, RNG_SEED + 7):
        assert list(mh(*x, *pv)) == list(f_mh(*x, *pv)) and list(out(*x, *pv)) == list(f_out(*x, *pv))
        x2 = excess.consistent_state(params, *x) + rng.normal(0, 1e-3, 10)
        assert list(G(*x2, *pv)) == list(f_G(*x2, *pv)) and list(Gd(*x2, *pv)) == list(f_Gd(*x2, *pv))
        assert list(P(x[0], x[1], *pv)) == list(f_P(x[0], x[1], *pv))


def test_generated_cache_key_and_corrupted_file(tmp_path, monkeypatch):
    """The key covers every module of analytic/butterfly and the sympy version; a file failing its
    checksum is rebuilt with the same text, then served from disk."""
    import sympy as sp
    from analytic.butterfly import generated
    pkg = Path(generated.__file__).parent
    assert set(generated.SOURCES) == {f.stem for f in pkg.glob("*.py")}    # a new module joins the key
    key = generated.key_source("model2", "py")
    for name in ("symbolic.py", "reduced.py", "excess.py", "generated.py"):
        assert (pkg / name).read_text() in key
    assert f"sympy {sp.__version__}" in key
    keys = {generated.key_source(g, f) for g in generated.GROUPS for f in generated.FLAVOURS}
    assert len(keys) == len(generated.GROUPS) * len(generated.FLAVOURS)
    monkeypatch.setenv("CROSSVAL_CACHE_DIR", str(tmp_path))
    first = generated.entry("model2", "py")
    assert first.built and first.path.parent == tmp_path
    first.path.write_text(first.path.read_text() + "G = None\n")       # corrupted: checksum fails
    again = generated.entry("model2", "py")
    assert again.built and again.text == first.text and "G = None" not in again.path.read_text()
    assert not generated.entry("model2", "py").built


def test_warm_start_does_not_derive(result):
    """A fresh process on the warm cache (the harness run above filled it) prepares every side and
    runs models 1 and 2 without any derivation or code printing (sympy's cse and lambdify refuse)."""
    import subprocess
    import sys
    code = "\n".join([
        "import sympy",
        "def _no(*a, **k): raise AssertionError('sympy printing called on a warm cache')",
        "sympy.lambdify = sympy.cse = _no",
        "from analytic.butterfly import excess, reduced, simulate, symbolic",
        "from crossval.systems.butterfly import SYSTEM, runs",
        "p = SYSTEM.load(SYSTEM.model_paths()[0])",
        "simulate.prepare(p, ('centre', 'outline'), model2=True)",
        "sc = SYSTEM.scenarios(p)['contact_loss']",
        "runs.run_model1(p, sc); runs.run_model2(p, sc)",
        "misses = [f.cache_info().misses for f in (reduced.derive, excess.derive, symbolic.kinematics)]",
        "assert misses == [0, 0, 0], misses",
        "print('warm ok')"])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0 and "warm ok" in done.stdout, done.stderr[-2000:]


def test_scalar_footpoint_equals_the_vector_one():
    """The twin's per-sample footpoint (scalar math) against Outline.footpoint and the normal,
    tangent and centre-path speed there, at seeded points near the centre path."""
    rng = np.random.default_rng(RNG_SEED + 8)
    beta = rng.uniform(-np.pi, np.pi, 50)
    pts = OUT.centre_path(beta) + rng.normal(0, 1e-4, (50, 2))
    b_vec, d_vec = OUT.footpoint(pts)
    for i, (x, z) in enumerate(pts):
        b, d, n, t, speed = OUT.footpoint_frame(x, z)
        assert abs(b - b_vec[i]) < 1e-14 and abs(d - d_vec[i]) < 1e-15
        assert np.abs(np.array(n) - OUT.outward_normal(b)).max() < 1e-15
        assert np.abs(np.array(t) - OUT.unit_tangent(b)).max() < 1e-15
        assert abs(speed - OUT.centre_path_speed(b)) < 1e-15
        b2, _, _, _, _ = OUT.footpoint_frame(x, z, beta0=b_vec[i] + 1e-3)
        assert abs(b2 - b_vec[i]) < 1e-14
