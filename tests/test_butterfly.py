"""Butterfly robot: geometry, derivation, models 1 and 2, MJCF, bad input, agreement thresholds.

Run alone with ``.venv/bin/pytest tests/test_butterfly.py -q -p no:cacheprovider`` (57 tests, about 18-22 s).
"""
from __future__ import annotations


import mujoco
import numpy as np
import pytest
from scipy.integrate import quad

from analytic.butterfly import excess, reduced
from analytic.butterfly.geometry import Outline
from analytic.butterfly.integrate import rk4_zoh
from analytic.butterfly.params import Params
from analytic.butterfly.scenarios import SinePulse
from crossval.errors import ModelError, OutsideAnalyticModel, SimulationError
from crossval.mjcf import check_data, load_model
from crossval.systems import butterfly as B

XML = B.DEFAULT_MODEL
RHO = float(np.sqrt(0.01655**2 - 0.0125**2))
OUT = Outline(0.1095, 0.0405, RHO)
RNG_SEED = 20240604


@pytest.fixture(scope="module")
def params():
    return Params.from_model(load_model(XML), XML)


@pytest.fixture(scope="module")
def results():
    """All three scenarios once (two forked workers), shared by the agreement tests."""
    return B.simulate_all(B.SCENARIOS, jobs=2)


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


BAD = [
    (("<body name=\"ball\"", "<body name=\"marble\""), ModelError, "body 'ball'"),
    (("<motor name=\"frame_motor\"", "<motor name=\"motor\""), ModelError, "actuator 'frame_motor'"),
    (("name=\"butterfly_contact_half_distance\"", "name=\"half_distance\""), ModelError,
     "butterfly_contact_half_distance"),
    (("data=\"0.1095 0.0405\"", "data=\"0.11 0.0405\""), ModelError, "deviate"),
    (("size=\"0.01655\"", "size=\"0.012\""), ModelError, "must exceed"),
    (("axis=\"0 1 0\" damping=\"0\"", "axis=\"0 0 1\" damping=\"0\""), OutsideAnalyticModel, "axis"),
    (("axis=\"0 1 0\" damping=\"0\"", "axis=\"0 1 0\" damping=\"-0.1\""), ModelError, "damping"),
    (("gravity=\"0 0 -9.81\"", "gravity=\"0.5 0 -9.81\""), OutsideAnalyticModel, "gravity"),
    (("mass=\"0.003\"", "mass=\"0\""), ModelError, "mass"),
]


@pytest.mark.parametrize("edit, exc, words", BAD, ids=[b[2] for b in BAD])
def test_bad_input_raises_naming_the_file(variant, edit, exc, words):
    path = variant(XML, edit)
    with pytest.raises(exc) as info:
        Params.from_model(load_model(path), path)
    assert words in str(info.value)
    assert str(path) in str(info.value)


def _drop_lines(path, tmp_path, keep):
    out = tmp_path / "edited.xml"
    out.write_text("".join(line for line in path.read_text().splitlines(True) if keep(line)))
    return out


CHAIN_EDITS = {
    # five consecutive front capsules removed: a gap in the chain
    "gap": lambda line: not any(f'name="front_edge_{k}"' in line for k in range(100, 105)),
    # the back plate removed: one plate only
    "one plate": lambda line: 'name="back_edge_' not in line,
}


@pytest.mark.parametrize("edit, words", [("gap", "not closed and contiguous"), ("one plate", "back (y < 0)")])
def test_broken_capsule_chain_raises(tmp_path, edit, words):
    path = _drop_lines(XML, tmp_path, CHAIN_EDITS[edit])
    with pytest.raises(ModelError, match=r"plate") as info:
        Params.from_model(load_model(path), path)
    assert words in str(info.value) and str(path) in str(info.value)


def test_unequal_plates_raise(tmp_path):
    """Front plate with one capsule split in two (still closed and on the outline): not a mirror image."""
    text = XML.read_text()
    line = next(ln for ln in text.splitlines() if 'name="front_edge_7"' in ln)
    nums = [float(v) for v in line.split('fromto="')[1].split('"')[0].split()]
    a, b = np.array(nums[:3]), np.array(nums[3:])
    # split point: on the capsule-axis curve (the outline offset by -r_e rho/R), at y = w
    beta, _ = OUT.footpoint((0.5 * (a + b))[[0, 2]])
    xz = OUT.centre_path(beta, offset=-5e-4 * RHO / 0.01655)
    m = np.array([xz[0], a[1], xz[1]])
    f = lambda u, v: " ".join(f"{x:.12g}" for x in (*u, *v))  # noqa: E731
    new = line.replace(line.split('fromto="')[1].split('"')[0], f(a, m)) + "\n" + \
        line.replace('front_edge_7', 'front_edge_7b').replace(line.split('fromto="')[1].split('"')[0], f(m, b))
    path = tmp_path / "split.xml"
    path.write_text(text.replace(line, new))
    with pytest.raises(ModelError, match="1931 and 1930 edge capsules"):
        Params.from_model(load_model(path), path)


def test_ball_that_cannot_collide_raises(variant):
    path = variant(XML, ('name="ball_geom" type="sphere" size="0.01655" contype="1" conaffinity="2"',
                         'name="ball_geom" type="sphere" size="0.01655" contype="0" conaffinity="0"'))
    with pytest.raises(ModelError, match="cannot collide") as info:
        Params.from_model(load_model(path), path)
    assert str(path) in str(info.value)


def test_rotated_frame_body_raises(variant):
    path = variant(XML, ('<body name="frame">', '<body name="frame" euler="0.1 0 0">'))
    with pytest.raises(OutsideAnalyticModel, match="must not be rotated"):
        Params.from_model(load_model(path), path)


def test_excluded_contact_is_a_simulation_error(variant):
    """A ball that never touches the plates (here an <exclude> pair, which Params cannot see)."""
    from analytic.butterfly.twin import Twin
    path = variant(XML, ("  <actuator>", '  <contact>\n    <exclude body1="frame" body2="ball"/>\n  </contact>\n\n'
                                         "  <actuator>"))
    with pytest.raises(SimulationError, match="touches no plate") as info:
        Twin(path).run(0.01, B.PERIOD)
    assert str(path) in str(info.value)


def test_ripple_beyond_the_bracket_raises(tmp_path):
    """A chain so coarse (0.1 rad pieces on the lobes) that its ripple exceeds the 1e-4 m bracket."""
    from analytic.butterfly import build_mjcf
    from analytic.butterfly.mjcf_geometry import centre_locus_ripple
    path = tmp_path / "coarse.xml"
    path.write_text(build_mjcf.render(h_coarse=0.1))
    m = load_model(path)
    with pytest.raises(ModelError, match="leaves the"):
        centre_locus_ripple(m, Params.from_model(m, path), n_samples=2000)
    with pytest.raises(ModelError, match="leaves the"):
        B.validate_model(m, str(path))
    B.validate_model(load_model(XML), str(XML))                      # the bundled model passes


def test_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match="file not found"):
        B.run(tmp_path / "nope.xml", "pulse")


def test_unknown_scenario():
    with pytest.raises(ValueError, match="unknown butterfly scenario"):
        B.run(None, "somersault")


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


@pytest.mark.parametrize("model", ["reduced", "excess"])
def test_energy_conserved_without_input_and_damping(params, model):
    x0 = [0.0, 0.2, 0.5, 0.0]
    if model == "reduced":
        T, X, U = rk4_zoh(reduced.make_rhs(params), x0, 0.5, 1e-3, 2)
        E = reduced.outputs(params, T, X, U)["energy"]
    else:
        T, X, U = rk4_zoh(excess.make_rhs(params), excess.consistent_state(params, *x0), 0.5, 1e-3, 2)
        p = params
        V = X[:, 5:]
        E = 0.5 * (p.frame_inertia * V[:, 0]**2 + p.ball_mass * (V[:, 1]**2 + V[:, 2]**2)
                   + p.ball_inertia * V[:, 3]**2) + p.ball_mass * p.gravity * X[:, 2]
    kinetic = 0.5 * params.frame_inertia * 0.5**2
    assert np.abs(E - E[0]).max() < 1e-9 * kinetic


def test_rk4_step_halving(params):
    sig = SinePulse(0.008, 0.2)
    f = reduced.make_rhs(params)
    _, X2, _ = rk4_zoh(f, [0, 0, 0, 0], 0.5, 1e-3, 2, signal=sig)
    _, X4, _ = rk4_zoh(f, [0, 0, 0, 0], 0.5, 1e-3, 4, signal=sig)
    assert np.abs(X2 - X4).max() < 1e-10


# ------------------------------------------------------------------------------ agreement
def _records(results, scenario):
    return {(c.reference, c.candidate, c.metric): c for c in B._metrics(results[scenario])}


@pytest.mark.parametrize("scenario", B.SCENARIOS)
def test_models_agree_and_constraints_hold(results, scenario):
    r = _records(results, scenario)
    assert r[("model1", "model2", "ball_position_max_abs_m")].value < B.TOL_MODELS_M
    assert r[("model1", "model2", "normal_force_max_abs_N")].value < B.TOL_MODELS_N
    assert r[("model2", "model2", "constraint_drift_max_abs_m")].value < B.TOL_MODELS_M


def test_pulse_meets_the_issue_aims(results):
    r = _records(results, "pulse")
    assert results["pulse"]["t_window"] == pytest.approx(1.5)        # contact held throughout
    assert r[("model1", "mujoco", "ball_position_max_abs_m")].value <= 2e-5
    assert r[("model1", "mujoco", "normal_force_max_rel_ratio")].value <= 0.01
    failed = [k for k, c in r.items() if not c.passed]
    assert not failed


@pytest.mark.parametrize("scenario", B.SCENARIOS)
def test_rolling_rule_centre_path_not_outline(results, scenario):
    r = _records(results, scenario)
    good = r[("rule:centre-path", "mujoco", "spin_rule_rms_rad_s")].value
    wrong = r[("rule:outline", "mujoco", "spin_rule_rms_rad_s")].value
    assert wrong > B.MIN_WRONG_RULE_RAD_S
    assert wrong > 20 * good
    if scenario == "pulse":
        # dynamic confirmation: model 1 with the outline-arc-length term misses MuJoCo by millimetres
        right = r[("model1", "mujoco", "ball_position_max_abs_m")].value
        off = r[("model1:outline-rule", "mujoco", "ball_position_max_abs_m")].value
        assert off > 1e-3 and off > 100 * right


@pytest.mark.parametrize("scenario", ["pd_turn", "contact_loss"])
def test_late_scenarios_position_and_angle(results, scenario):
    r = _records(results, scenario)
    assert r[("model1", "mujoco", "ball_position_max_abs_m")].passed
    assert r[("model1", "mujoco", "frame_angle_max_abs_rad")].passed
    # comparison stops before model 2's contact loss, never after
    res = results[scenario]
    assert res["t_window"] < res["t_N0"]


@pytest.mark.parametrize("scenario", B.SCENARIOS)
def test_normal_force_within_one_percent(results, scenario):
    """The issue's 1 % aim, in every scenario, with the low-pass of FORCE_BOX/FORCE_PASSES, over the
    window that ends (for every record) at the onset of the vertex-hop regime.

    The former single 10 ms box stays reported (informational): in the late scenarios it fails
    the 1 % even on the shortened window because it samples MuJoCo's crease/vertex velocity jitter."""
    r = _records(results, scenario)
    res = results[scenario]
    c = r[("model1", "mujoco", "normal_force_max_rel_ratio")]
    assert c.passed and c.value < B.TOL_FORCE_REL
    box = r[("model1", "mujoco", "normal_force_box10ms_max_rel_ratio")].value
    past = r[("model1", "mujoco", "normal_force_past_hop_onset_max_rel_ratio")]
    hops = r[("model1", "mujoco", "hop_regime_samples_count")].value
    if scenario == "pulse":
        assert hops == 0 and c.value < 1e-3 and np.isinf(res["t_hop"])
    else:
        assert res["window_limit"].startswith("vertex-hop") and res["t_window"] == res["t_hop"]
        assert box > B.TOL_FORCE_REL                   # the old protocol still fails the aim
        assert past.tolerance is None and past.value > c.value
        assert 0 < hops < 60                           # the hop regime: the last tens of ms of rolling
        v = res["outline"].centre_path_speed(res["X1"][:, 1]) * res["X1"][:, 3]
        ratio = res["params"].ball_mass * v**2 / res["params"].vertex_arc_radius / res["o1"]["normal_force"]
        span = (res["T"] >= res["t_hop"]) & (res["T"] <= res["t_rolling"])
        assert np.all(ratio[span] >= 1) and np.all(ratio[res["T"] < res["t_hop"]] < 1)   # once hopping, it stays
        assert r[("model1", "mujoco", "contact_gap_samples_count")].value > 0


def test_sliding_phase_reduces_to_model1(params):
    """Newton-Euler of the sliding phase with the friction set to model 1's rolling traction gives
    model 1's accelerations and normal force (independent route: Lagrangian vs free-body)."""
    from analytic.butterfly import sliding
    f1 = reduced.make_rhs(params)
    for x in _states(10, RNG_SEED + 2):
        o = reduced.outputs(params, [0.0], x[None], [0.01])
        N, T = o["normal_force"][0], o["tangential_force"][0]
        fs = sliding.make_rhs(params, T / N / params.traction_limit, with_forces=True)
        xs = np.r_[x, x[2] + params.outline.centre_path_speed(x[1]) * x[3] / params.rho]
        d, Ns = fs(0.0, xs, 0.01)
        assert np.abs(d[2:4] - f1(0.0, x, 0.01)[2:]).max() <= 1e-10 * max(1.0, np.abs(d[2:4]).max())
        assert abs(Ns - N) < 1e-12


def test_window_length_is_judged(results):
    """The window cannot shrink silently: window_end_s is a judged lower bound."""
    full = {s: _records(results, s)[("model1", "mujoco", "window_end_s")] for s in B.SCENARIOS}
    assert full["pulse"].tolerance == pytest.approx(1.5) and full["pulse"].bound == "min"
    for s in ("pd_turn", "contact_loss"):
        assert full[s].tolerance == pytest.approx(B.WINDOW_MIN_FRACTION * results[s]["t_model_end"])
    assert all(c.passed for c in full.values())
    shrunk = dict(results["contact_loss"], t_window=0.05)
    assert not _records({"x": shrunk}, "x")[("model1", "mujoco", "window_end_s")].passed


def test_traction_limit_of_the_inclined_contacts(params, results):
    """|T| <= mu R/rho N: the in-plane normal force is 2 f_n rho/R, the friction along t up to 2 mu f_n."""
    assert params.traction_limit == pytest.approx(params.friction * 0.01655 / RHO, rel=1e-12)
    res = results["contact_loss"]
    i = np.searchsorted(res["T"], res["t_slip_model"])
    assert abs(res["T2"][i]) / res["N2"][i] >= params.traction_limit
    assert abs(res["T2"][i - 1]) / res["N2"][i - 1] < params.traction_limit


def test_force_lowpass_response():
    """The shared low-pass: unity at DC, passes the slow force dynamics, rejects the piece-crossing
    band (250-640 Hz) two orders of magnitude better than the former 11-sample box."""
    t = np.arange(0, 0.4, 1e-3)
    mid = slice(20, -20)

    def gain(f):
        x = np.cos(2 * np.pi * f * t)
        return np.abs(B._lowpass(x)[mid]).max()

    assert np.allclose(B._lowpass(np.full(t.size, 0.7))[mid], 0.7, rtol=1e-14, atol=0)
    assert gain(2.0) > 0.99                                  # the scenarios' force changes: < 10 Hz
    assert 0.68 < gain(46.0) < 0.73                          # -3 dB at 46 Hz (the old box: 40 Hz)
    for f in (250.0, 333.3, 500.0):
        assert gain(f) < 0.01
    box = np.abs(B._moving_average(np.cos(2 * np.pi * 500.0 * t), 11)[mid]).max()
    assert box > 0.09                                        # 1/11 at the Nyquist frequency


def test_vertex_arc_radius_from_the_chain(params):
    """rho' = rho (1 + r_e/R) equals the in-plane distance of a ball touching a capsule end."""
    from analytic.butterfly.mjcf_geometry import capsule_axes
    _, _, w = capsule_axes(load_model(XML), params)
    R, re = params.ball_radius, params.edge_radius
    assert params.vertex_arc_radius == pytest.approx(np.sqrt((R + re) ** 2 - w * w), rel=1e-12)
    assert params.vertex_arc_radius == pytest.approx(RHO * (1 + 5e-4 / 0.01655), rel=1e-9)


def test_quick_mode_is_a_subset_with_the_same_values(results):
    """run(quick=True): model 1 and MuJoCo only; the shared records carry the same numbers."""
    quick = {(c.reference, c.candidate, c.metric): c for c in B.run(None, "contact_loss", quick=True)}
    full = _records(results, "contact_loss")
    geometry = {k for k in quick if k[0] == "exact_centre_path"}
    assert {k[2] for k in geometry} == {"centre_locus_ripple_max_abs_m", "centre_locus_ripple_concave_max_abs_m"}
    assert {k for k in quick if "liftoff" not in k[2]} - geometry < set(full)
    assert not any("model2" in (k[0], k[1]) for k in quick)
    assert all(c.passed for c in quick.values())
    for k in ("ball_position_max_abs_m", "normal_force_max_rel_ratio", "ball_spin_rms_rad_s"):
        assert quick[("model1", "mujoco", k)].value == pytest.approx(full[("model1", "mujoco", k)].value,
                                                                     rel=1e-9)
    # the lift-off bracket from model 1's forces instead of model 2's multipliers
    assert quick[("model1", "mujoco", "liftoff_time_difference_s")].value == pytest.approx(
        full[("model2", "mujoco", "liftoff_time_difference_s")].value, abs=1e-9)


def test_generator_reproduces_the_shipped_files():
    from analytic.butterfly import build_mjcf
    assert build_mjcf.render() == XML.read_text()
    for stem, kw in build_mjcf.VARIANTS.items():
        text = (build_mjcf.VARIANT_DIR / f"{stem}.xml").read_text()
        assert text == build_mjcf.render(**kw)
        assert "VARIANT:" in text.splitlines()[1]


def test_contact_loss_times(results):
    res = results["contact_loss"]
    assert 0.5 < res["t_N0"] < 0.7                       # model 2's normal force crosses zero
    assert res["t_slip_model"] < res["t_N0"]            # friction saturates first
    # the sliding phase (kinetic friction mu R/rho N after the slip onset) reaches N = 0 earlier
    assert res["t_slip_model"] < res["t_slide_N0"] < res["t_N0"] and res["slide"]["slip_sign_ok"]
    assert res["t_slip_model"] - B.LIFTOFF_MARGIN_S <= res["t_liftoff_mj"] <= res["t_slide_N0"] + B.LIFTOFF_MARGIN_S
    assert np.isinf(results["pulse"]["t_liftoff_mj"])   # the pulse keeps the ball on


def test_figures_and_errata(results, tmp_path, params):
    files = B._figures(results, tmp_path)
    assert len(files) == 4
    for f in files:
        assert (tmp_path / f).stat().st_size > 10_000
    rows = B.errata(params)
    assert {e.verdict for e in rows} <= {"agrees", "ocr-noise", "erratum"}
    offset = next(e for e in rows if "offset constraint" in e.item)
    assert offset.verdict == "erratum" and "mm" in offset.evidence


def test_measured_chord_ripple_matches_sagitta(params):
    """The capsule chain's ball-centre locus against the exact path: the measured ripple equals
    the chord sagitta L^2 kappa / 8 of the outline (L = |c'| h, h the vertex step, kappa the
    outline curvature): the locus is the rho' parallel of the polyline."""
    from analytic.butterfly.mjcf_geometry import centre_locus_ripple
    beta, ripple = centre_locus_ripple(load_model(XML), params, n_samples=6000)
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


def test_report_section(results, tmp_path, monkeypatch):
    """report() end to end on the cached scenario results (no re-simulation)."""
    monkeypatch.setattr(B, "simulate_all", lambda names, model_path=None, jobs=1, progress=None: results)
    sec = B.report(tmp_path, jobs=1)
    assert sec.system == "butterfly" and len(sec.figures) == 4
    assert all((tmp_path / f).is_file() for f in sec.figures)
    assert "![butterfly_outline.png](butterfly_outline.png)" in sec.markdown
    metrics = {(c.scenario, c.metric) for c in sec.cases}
    assert ("geometry", "centre_locus_ripple_max_abs_m") in metrics
    assert ("contact_loss", "liftoff_after_slip_onset_s") in metrics
    assert all(c.metric.endswith(("_m", "_rad", "_rad_s", "_m_s", "_N", "_s", "_ratio", "_count"))
               for c in sec.cases)
    assert len(sec.errata) == 8
    # unjudged records print "-" in the pass column, judged ones yes/NO
    rows = [ln for ln in sec.markdown.splitlines() if "| contact_loss | model1 | mujoco | hop_regime_samples_count" in ln]
    assert rows and rows[0].endswith("| - | - |")
    rows = [ln for ln in sec.markdown.splitlines() if "| pulse | model1 | mujoco | ball_position_max_abs_m" in ln]
    assert rows and rows[0].endswith("| yes |")
