"""Tests of the Sphericle through the public System contract: derivation, kinematics,
linear models, MuJoCo agreement, premises, errata, and loud failures on bad MJCF.
One module-scoped ``harness.run(SYSTEM, checks=True, studies=True, jobs=2)`` feeds the
agreement/errata tests. Total run time ~30 s on 2 cores."""
from __future__ import annotations

import dataclasses
import json
from functools import partial

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from analytic.sphericle import derivation as D
from analytic.sphericle import dynamics as dyn
from analytic.sphericle import kinematics as K
from analytic.sphericle import linear as L
from analytic.sphericle import paper
from analytic.sphericle.params import Params
from analytic.sphericle.rotations import (cart_chart, cart_rotation, mat_to_quat, quat_to_mat, quats_to_mats,
                                          rotation_angle, shell_chart, shell_rotation)
from crossval.core import harness
from crossval.core.errors import ModelError, OutsideAnalyticModel, SimulationError, UsageError
from crossval.core.mjcf import load_model
from crossval.core.resources import model_path
from crossval.core.signals import DiscretePI, OpenLoop, SineSquaredPulse, Step, Zero, held_samples
from crossval.systems import get_system, recognise
from crossval.systems.sphericle import SYSTEM, Sphericle, checks, scenarios, sides, twin

DEFAULT_MODEL = model_path("sphericle.xml")
XML = DEFAULT_MODEL.read_text()
RICHARDSON = sides.RICHARDSON


@pytest.fixture(scope="module")
def params() -> Params:
    return SYSTEM.load(DEFAULT_MODEL)


def ptuple(p: Params):
    v = p.symbol_values()
    return tuple(v[k] for k in D.PARAM_NAMES)


# ------------------------------------------------------------------ params ----
def test_params_read_from_mjcf(params):
    assert params.shell_radius == pytest.approx(0.15)
    assert params.shell_inertia == pytest.approx(2 / 3 * params.shell_mass * params.shell_radius ** 2)
    assert params.com_offset == pytest.approx(0.05)
    assert params.cart_inertia == pytest.approx((0.003, 0.0049, 0.0067))
    # forward force enters as -rho on nu3 (forward = +x_cart), turning torque as 1 on nu4
    assert np.allclose(params.input_matrix, [[0, 0], [0, 0], [-0.15, 0], [0, 1]])
    assert params.side_slip_damping == pytest.approx(1e6)


def _write(tmp_path, text, name="bad.xml"):
    p = tmp_path / name
    p.write_text(text)
    return p


BAD = [
    ("missing shell", ('<body name="shell"', '<body name="ball"'), ModelError, "body 'shell'"),
    ("missing cart", ('<body name="cart"', '<body name="trolley"'), ModelError, "body 'cart'"),
    ("missing drive_forward", ('name="drive_forward"', 'name="fwd"'), ModelError, "drive_forward"),
    ("missing drive_turn", ('name="drive_turn"', 'name="turn"'), ModelError, "drive_turn"),
    ("missing no_side_slip", ('name="no_side_slip"', 'name="lat"'), ModelError, "no_side_slip"),
    ("COM above centre", ('<inertial pos="0 0 -0.10"', '<inertial pos="0 0 0.10"'), ModelError, "rho - h"),
    ("COM outside shell", ('<inertial pos="0 0 -0.10"', '<inertial pos="0 0 -0.20"'), ModelError, "offset h"),
    ("anisotropic shell", ('diaginertia="0.015 0.015 0.015"', 'diaginertia="0.015 0.016 0.015"'),
     OutsideAnalyticModel, "isotropic"),
    ("ctrl-dependent damper", ('gainprm="0"\n             biastype="affine"', 'gainprm="1e6"\n             biastype="affine"'),
     ModelError, "pure damper"),
    ("drive on constrained axis", ('gear="0 0 1 0 0 0"', 'gear="0.1 0 1 0 0 0"'), OutsideAnalyticModel, "axis x"),
    ("joint damping", ('<joint name="cart_ball" type="ball" pos="0 0 0"/>',
                       '<joint name="cart_ball" type="ball" pos="0 0 0" damping="0.1"/>'),
     OutsideAnalyticModel, "damping"),
    ("zero radius", ('type="sphere" size="0.15"', 'type="sphere" size="0"'), ModelError, ""),
    ("negative cart mass", ('mass="2.0"', 'mass="-2.0"'), ModelError, ""),
    ("zero cart inertia", ('diaginertia="0.0030 0.0049 0.0067"', 'diaginertia="0.0030 0 0.0067"'),
     ModelError, "inertia"),
    ("negative side-slip damping", ('biasprm="0 0 -1e6"', 'biasprm="0 0 1e6"'), ModelError, "kv"),
    ("extra massive body", ('<geom name="cart_body"', '<body name="battery" pos="0 0 -0.1"><inertial pos="0 0 0" '
                            'mass="0.5" diaginertia="1e-4 1e-4 1e-4"/></body>\n        <geom name="cart_body"'),
     OutsideAnalyticModel, "battery"),
    ("colliding cart geom", ('class="decor" type="box"', 'type="box" mass="0"'), OutsideAnalyticModel, "collide"),
    ("no torsional friction", (('size="0.15" material="shell" condim="4"', 'size="0.15" material="shell" condim="3"'),
                               ('material="grid" condim="4"', 'material="grid" condim="3"')),
     OutsideAnalyticModel, "condim"),
    ("floor lifted", ('<geom name="floor" type="plane"', '<geom name="floor" type="plane" pos="0 0 0.1"'),
     OutsideAnalyticModel, "z = 0"),
    ("explicit integrator", ('integrator="implicitfast"', 'integrator="RK4"'), ModelError, "implicit"),
    ("contact disabled", ('gravity="0 0 -9.81"/>', 'gravity="0 0 -9.81"><flag contact="disable"/></option>'),
     OutsideAnalyticModel, "contact"),
    ("force-limited damper", ('biasprm="0 0 -1e6"/>', 'biasprm="0 0 -1e6" forcerange="-0.1 0.1"/>'),
     OutsideAnalyticModel, "force-limited"),
    ("ball joint limited", ('<joint name="cart_ball" type="ball" pos="0 0 0"/>',
                            '<joint name="cart_ball" type="ball" pos="0 0 0" range="0 0.5"/>'),
     OutsideAnalyticModel, "limits"),
    ("filtered drive", ('<motor name="drive_turn"', '<general name="drive_turn" dyntype="filter" dynprm="0.1"'),
     OutsideAnalyticModel, "plain motor"),
    ("forward gear not rho", ('gear="0 -0.15 0 0 0 0"', 'gear="0 -0.10 0 0 0 0"'), ModelError, "+-rho"),
    ("forward gear turns", ('gear="0 -0.15 0 0 0 0"', 'gear="0 -0.15 0.2 0 0 0"'), ModelError, "+-rho"),
    ("turn gear not 1", ('gear="0 0 1 0 0 0"', 'gear="0 0 2 0 0 0"'), ModelError, "u_tau"),
    ("rolling friction", (('material="grid" condim="4"', 'material="grid" condim="6"'),
                          ('friction="1.0 0.05 0" solref', 'friction="1.0 0.05 0.001" solref')),
     OutsideAnalyticModel, "rolling friction"),
    ("shell margin", ('size="0.15" material="shell" condim="4"', 'size="0.15" material="shell" condim="4" margin="0.01"'),
     OutsideAnalyticModel, "margin"),
    ("cart gravcomp", ('<body name="cart" pos="0 0 0">', '<body name="cart" pos="0 0 0" gravcomp="1">'),
     OutsideAnalyticModel, "gravcomp"),
    ("solref override", ('gravity="0 0 -9.81"/>', 'gravity="0 0 -9.81" o_solref="0.01 1"><flag override="enable"/></option>'),
     OutsideAnalyticModel, "override"),
    ("damper not on the joint", ('<general name="no_side_slip" joint="cart_ball"',
                                 '<general name="no_side_slip" jointinparent="cart_ball"'),
     OutsideAnalyticModel, "no_side_slip"),
    ("contact timeconst below 4 dt", ('solref="0.002 1"', 'solref="0.00015 1"'), OutsideAnalyticModel, "time constant"),
    ("timestep not dividing the hold period", ('timestep="0.00005"', 'timestep="0.0003"'), ModelError, "hold period"),
    ("odd steps per hold period", ('timestep="0.00005"', 'timestep="0.0004"'), ModelError, "twice the"),
    ("stiff direct solref", ('solref="0.002 1"', 'solref="-1e9 -3e4"'), OutsideAnalyticModel, "time constant"),
]


@pytest.mark.parametrize("label,edit,exc,words", BAD, ids=[b[0] for b in BAD])
def test_bad_mjcf_fails_loudly(tmp_path, label, edit, exc, words):
    text = XML
    for old, new in (edit if isinstance(edit[0], tuple) else (edit,)):
        assert old in text, f"test edit for {label} does not match the model text"
        text = text.replace(old, new, 1)
    path = _write(tmp_path, text)
    with pytest.raises(exc) as info:
        SYSTEM.load(path)
    msg = str(info.value)
    assert str(path) in msg and words in msg
    with pytest.raises(ModelError):            # the harness refuses too
        harness.run(SYSTEM, mjcfs=[path], scenarios=["straight"], checks=False)


def test_shell_not_resting_on_floor_refused(tmp_path):
    """A shell that starts in the air has not settled at t = 0: refused, not compared."""
    path = _write(tmp_path, XML.replace('<body name="shell" pos="0 0 0.15">', '<body name="shell" pos="0 0 0.6">'))
    with pytest.raises(SimulationError, match="contacts|settled"):
        harness.run(SYSTEM, mjcfs=[path], scenarios=["free_swing"], checks=False)


def test_damper_preload_removes_release_transient(params):
    """Released tilted from rest, the side-slip damper carries no torque in its first
    steps and the contact slips (~7e-4 m/s); preloaded it does not (see
    preload_side_slip_damper)."""
    import copy
    import mujoco
    path, p = DEFAULT_MODEL, params
    model = load_model(path)
    data = mujoco.MjData(model)
    for _ in range(int(round(twin.SETTLE / model.opt.timestep))):
        mujoco.mj_step(model, data)
    data.qvel[:] = 0.0
    data.qpos[7:11] = mat_to_quat(cart_rotation(*scenarios.FREE_SWING_TILT))

    def max_slip(d, n=100):
        worst = 0.0
        for _ in range(n):
            mujoco.mj_step(model, d)
            w = quat_to_mat(d.qpos[3:7]) @ d.qvel[3:6]
            vc = d.qvel[:3] + np.cross(w, [0.0, 0.0, -(p.shell_radius - (p.shell_radius - d.qpos[2]) / 2)])
            worst = max(worst, float(np.hypot(vc[0], vc[1])))
        return worst
    plain = max_slip(copy.copy(data))
    w0 = twin.preload_side_slip_damper(model, data, path)
    pre = max_slip(copy.copy(data))
    assert plain > 1e-4 and pre < 2e-6 and pre < plain / 300
    assert 1e-7 < abs(w0) < 1e-5          # tau / kv with tau ~ 0.6 N m, kv = 1e6


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match="file not found"):
        harness.run(SYSTEM, mjcfs=[tmp_path / "nope.xml"], scenarios=["turning"])


# -------------------------------------------------------------- derivation ----
def test_two_routes_agree(params):
    """Route A (Kane, rotation matrix) vs route B (Lagrange, Euler angles, S^T projection)."""
    rng = np.random.default_rng(7)
    p = ptuple(params)
    for _ in range(12):
        q = rng.uniform(-1.3, 1.3, 8)
        nu = rng.normal(size=4) * 2.0
        mb, n1b, n2b = D.lagrange_projected(q, nu, p)
        ma, n1a, n2a = D.kane_at(cart_rotation(*q[5:]), nu, p)
        assert np.abs(ma - mb).max() <= 1e-12 * np.abs(ma).max()
        assert np.abs(n1a - n1b).max() <= 1e-12 * max(np.abs(n1a).max(), 1.0)
        assert np.abs(n2a - n2b).max() <= 1e-12 * np.abs(n2a).max() + 1e-15
        assert np.allclose(ma, ma.T, atol=1e-15) and np.linalg.eigvalsh(ma).min() > 0


def test_jacobians_consistent_with_rotations():
    """J_s printed (eq. 2) and J_u printed equal (dR/dt) R^T of eq. 1 / Fig. 3 (central differences)."""
    rng = np.random.default_rng(3)
    f = D.lagrange_functions()
    for _ in range(5):
        q = rng.uniform(-1.2, 1.2, 8)
        u, v, psi = q[2:5]
        r = shell_rotation(u, v, psi)
        eps = 1e-6
        cols = []
        for k in range(3):
            dq = np.zeros(3)
            dq[k] = eps
            w = (shell_rotation(*(q[2:5] + dq)) - shell_rotation(*(q[2:5] - dq))) / (2 * eps) @ r.T
            cols.append([w[2, 1], w[0, 2], w[1, 0]])
        assert np.abs(np.array(cols).T - K.shell_jacobian(u, v, psi)).max() < 1e-9
        al, be, ga = q[5:]
        ju_printed = np.array([[1, 0, np.sin(be)], [0, np.cos(al), -np.sin(al) * np.cos(be)],
                               [0, np.sin(al), np.cos(al) * np.cos(be)]])
        assert np.abs(np.asarray(f["J_u"](q), float) - ju_printed).max() < 1e-14
        assert np.abs(np.asarray(f["J_s"](q), float) - K.shell_jacobian(u, v, psi)).max() < 1e-14


def test_charts_roundtrip():
    rng = np.random.default_rng(5)
    for _ in range(20):
        uvp = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        assert np.allclose(shell_chart(shell_rotation(*uvp)), uvp, atol=1e-12)
        abg = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        assert np.allclose(cart_chart(cart_rotation(*abg)), abg, atol=1e-12)
        r = cart_rotation(*abg)
        assert np.abs(quat_to_mat(mat_to_quat(r)) - r).max() < 1e-14


# -------------------------------------------------------------- kinematics ----
def test_kinematic_fields_satisfy_constraints():
    rng = np.random.default_rng(11)
    rho = 0.15
    worst_printed = 0.0
    for _ in range(50):
        q = rng.uniform(-1.4, 1.4, 6)
        a = K.constraint_matrix(q, rho)
        g1, g2 = K.input_fields(q, rho)
        assert np.abs(a @ g1).max() < 1e-13 and np.abs(a @ g2).max() == 0.0
        worst_printed = max(worst_printed, np.abs(a @ paper.g1_printed(q, rho)).max())
    assert worst_printed > 0.1       # the printed 4th entry (extra 1/cos v) violates them


def test_global_integration_through_singularity():
    """Generic start, constant u1 and u2 != 0: closed form R_s(t) = R_z(theta) exp(t G)
    R_z(theta0)^T R_s(0), G = (u1/rho)[e_y]x - u2 [e_z]x (the rolling axis R_z(theta) e_y
    turns with the heading); the run passes within 0.01 rad of the chart pole v = -pi/2."""
    from scipy.linalg import expm
    from analytic.sphericle.rotations import rot_z, skew
    rho, u1, u2, n, period = 0.15, 0.1, 0.3, 400, 0.01
    q0 = np.array([0.1, -0.2, 0.7, -0.8, 0.5, 0.9])
    res = K.integrate_global(q0, np.full(n, u1), np.full(n, u2), period, rho)
    t, th0 = res["time"], q0[5]
    gen = (u1 / rho) * skew([0, 1, 0]) - u2 * skew([0, 0, 1])
    r0 = rot_z(th0).T @ shell_rotation(*q0[2:5])
    err = max(rotation_angle(rot_z(th0 + u2 * tk) @ expm(tk * gen) @ r0, r) for tk, r in zip(t, res["R_s"]))
    assert err < 1e-9
    th = th0 + u2 * t
    xy = q0[:2] + (u1 / u2) * np.column_stack([np.sin(th) - np.sin(th0), np.cos(th0) - np.cos(th)])
    assert np.abs(res["xy"] - xy).max() < 1e-10
    v = res["chart"][:, 1]
    k_pole = int(np.argmax(np.abs(v)))
    assert np.abs(v).max() > np.pi / 2 - 1e-2 and 0 < k_pole < n      # through the singularity, mid-run
    # eq. 3 in the chart (g1, g2 as derived) agrees where the chart is regular
    k = int(np.argmax(np.abs(v[:k_pole]) > 1.2)) if np.any(np.abs(v[:k_pole]) > 1.2) else k_pole // 2
    qc = K.integrate_chart(q0, u1, u2, t[k], rho)
    assert rotation_angle(shell_rotation(*qc[2:5]), res["R_s"][k]) < 1e-8
    assert np.abs(qc[:2] - res["xy"][k]).max() < 1e-9


# ------------------------------------------------------------------ energy ----
def test_energy_conserved_analytic(params):
    s0 = dyn.rest_state()
    s0[6:10] = mat_to_quat(cart_rotation(0.4, -0.3, 0.5))
    s0[10:14] = [0.6, -0.4, 1.5, 2.0]
    states, _, _ = dyn.simulate(params, s0, np.zeros((200, 2)), 0.01)
    e = np.array([dyn.energy(s, params) for s in states])
    assert np.ptp(e) < 1e-10 * abs(e).max()


def test_printed_n_breaks_energy(params):
    """Evidence behind the N_i(j,j) erratum: the model without squared terms is not conservative."""
    assert checks.printed_n_energy_drift(params) > 1e-3


# ------------------------------------------------------------------ linear ----
def test_linearization_matches_print_and_rank(params):
    pp = paper.paper_assumption(params)
    a0, b0 = L.full_linearization(pp)
    ap, bp = paper.linear_printed(params.shell_mass, params.shell_inertia, params.cart_mass,
                                  params.shell_radius, params.cart_inertia[2], params.gravity)
    assert np.abs(a0 - ap).max() < 1e-12 and np.abs(b0 - bp).max() < 1e-14
    assert L.controllability_rank(params) == 6
    assert L.controllability_rank(pp) == 6
    # numeric linearization of the route-A rhs agrees with the symbolic one (nu rows)
    a, b = L.full_linearization(params)
    p = ptuple(params)
    eps = 1e-6
    for k in (5, 6, 7):     # alpha, beta, gamma
        ang = np.zeros(3)
        ang[k - 5] = eps
        def nudot(angles):
            m, n1, n2 = D.kane_at(cart_rotation(*angles), np.zeros(4), p)
            return np.linalg.solve(m, -n2)
        col = (nudot(ang) - nudot(-ang)) / (2 * eps)
        assert np.abs(col - a[8:, k]).max() < 1e-6 * max(1.0, np.abs(a[8:, k]).max())


def test_longitudinal_model(params):
    a_f, b_f = L.longitudinal_numeric(params, 0.0, "force")
    a12, b12 = L.full_linearization(params)
    p, q = L.longitudinal_projection()
    assert np.abs(p @ a12 @ q - a_f).max() < 1e-12
    assert np.abs(p @ b12[:, :1] - b_f).max() < 1e-12
    # eq. 18 (acceleration input) follows from the force model by eliminating u_f
    mu = 0.3
    a_f, b_f = L.longitudinal_numeric(params, mu, "force")
    a_a, b_a = L.longitudinal_numeric(params, mu, "acc")
    k = b_f[2, 0] / b_f[3, 0]
    assert np.allclose(a_a[2], a_f[2] - k * a_f[3], rtol=1e-12, atol=1e-12)
    assert b_a[2, 0] == pytest.approx(k, rel=1e-12)
    # and differs from the print in B3 and the friction sign
    a_p, b_p = paper.longitudinal_printed(params.shell_mass, params.shell_inertia, params.cart_mass,
                                          params.shell_radius, params.com_offset, params.cart_inertia[1],
                                          params.gravity, mu)
    assert np.allclose(a_a[2, :2], a_p[2, :2], rtol=1e-12)
    assert a_a[2, 2] == pytest.approx(-a_p[2, 2], rel=1e-12)
    assert abs(b_a[2, 0] - b_p[2, 0]) > 0.1
    assert L.longitudinal_ranks_exact(params, 0.0, "acc") == (4, 4)
    assert L.longitudinal_ranks_exact(params, mu, "force") == (4, 4)
    assert checks.same_expression(L.longitudinal_ctrb_det(), L.longitudinal_ctrb_det_closed_form(), 1)


def test_longitudinal_input_follows_the_gear(tmp_path, params):
    """Q_alpha comes from the MJCF gear: flipping drive_forward's sign flips B of the
    force-input linear model, and the 12-state linearization agrees with it."""
    path = _write(tmp_path, XML.replace('gear="0 -0.15 0 0 0 0"', 'gear="0 0.15 0 0 0 0"'), "flipped.xml")
    pf = SYSTEM.load(path)
    assert pf.input_map[0][0] == pytest.approx(+0.15)
    _, b = L.longitudinal_numeric(params, 0.0, "force")
    a_f, b_f = L.longitudinal_numeric(pf, 0.0, "force")
    assert np.abs(b_f + b).max() < 1e-15 and np.abs(b).max() > 1.0
    a12, b12 = L.full_linearization(pf)
    p, _ = L.longitudinal_projection()
    assert np.abs(p @ b12[:, :1] - b_f).max() < 1e-12


# -------------------------------------------------------------- signals -------
def test_zoh_samples_midpoints():
    """The core law the scenarios use holds each channel's value at the period midpoint."""
    law = OpenLoop({"drive_forward": SineSquaredPulse(2.0, 1.0), "drive_turn": Step(0.5, 0.5)}, 0.25)
    u = held_samples(law, 4)
    tm = np.array([0.125, 0.375, 0.625, 0.875])
    assert np.allclose(u[:, 0], 2.0 * np.sin(np.pi * tm) ** 2)
    assert np.allclose(u[:, 1], [0, 0, 0.5, 0.5])


def test_scenario_inputs_are_the_documented_ones(params):
    """The turning input: 1.2 N sin^2 pulse over 1 s, then 5e-4 N m from t = 1 s, sampled at midpoints."""
    sc = SYSTEM.scenarios(params)["turning"]
    law = sc.law()
    assert law.names == ("drive_forward", "drive_turn") and sc.hold_period == 0.01 and sc.t_final == 10.0
    u = held_samples(law, sc.periods)
    tm = (np.arange(sc.periods) + 0.5) * sc.hold_period
    assert np.allclose(u[:, 0], np.where(tm < 1.0, 1.2 * np.sin(np.pi * tm) ** 2, 0.0), rtol=0, atol=1e-15)
    assert np.array_equal(u[:, 1], np.where(tm >= 1.0, 5e-4, 0.0))


# ------------------------------------------------- MuJoCo agreement + report ---
@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("sphericle_report")


@pytest.fixture(scope="module")
def result():
    return harness.run(SYSTEM, checks=True, studies=True, jobs=2)


@pytest.fixture(scope="module")
def written(result, report_dir):
    return SYSTEM.figures(result, report_dir)


@pytest.fixture(scope="module")
def section(result, written):
    return SYSTEM.section(result)


def test_report_all_cases_pass(result):
    bad = [(c.scenario, c.metric, c.value, c.tolerance, c.verdict) for c in result.records
           if c.verdict in ("fail", "outside")]
    assert not bad
    judged = [c for c in result.records if c.tolerance is not None]
    assert len(judged) >= 15
    rows = json.loads(json.dumps([c.to_json() for c in result.records]))      # summary.json layout, plain types
    assert all(type(d["passed"]) is bool and type(d["premise"]) is bool for d in rows)
    for c in result.records:
        assert c.system == "sphericle" and np.isfinite(c.value)
        assert c.metric.endswith(("_m", "_rad", "_rad_s", "_kg_m2", "_s", "_analytic", "_mujoco", "order", "_rel",
                                  "12state", "longitudinal", "_N", "_ratio_max", "_m_s"))


def _case(result, scenario, metric, candidate="mujoco", reference=None):
    hits = [c for c in result.records if c.scenario == scenario and c.metric == metric and c.candidate == candidate
            and c.reference not in ("analytic:dynamic(printed N)", "scenario_premise")
            and (reference is None or c.reference == reference)]
    assert len(hits) == 1, (scenario, metric, candidate, hits)
    return hits[0]


AGREEMENT = [
    ("turning", "track_8s_max_abs_m", 1e-4),
    ("turning", "track_max_abs_m", 1e-4),
    ("turning", "shell_angvel_max_abs_rad_s", 8.5e-4),
    ("turning", "cart_orientation_max_rad", 8.5e-4),
    ("straight", "shell_x_max_abs_m", 1.5e-5),
    ("straight", "cart_pitch_max_abs_rad", 2.3e-5),
    ("free_swing", "energy_rel_drift_mujoco", 9.8e-4),
]


@pytest.mark.parametrize("scenario,metric,tol", AGREEMENT)
def test_agreement_thresholds(result, scenario, metric, tol):
    c = _case(result, scenario, metric)
    assert c.value <= c.tolerance <= 1.11 * tol


@pytest.mark.parametrize("key", sorted(scenarios.DEFAULT_MODEL_TOL))
def test_computed_tolerances_match_former_constants(result, key):
    """Step-doubling tolerances on the default model: the former fixed 1.5 c dt were measured at
    dt = 1e-4 s; at the MJCF's 5e-5 s the integrator's part halves and the contact floor (which
    those constants left out) stays, so the computed tolerance lies between 0.45 and 1 times them."""
    c = _case(result, *key)
    assert "step-doubling" in c.note
    assert 0.45 * scenarios.DEFAULT_MODEL_TOL[key] <= c.tolerance <= scenarios.DEFAULT_MODEL_TOL[key]


def test_convergence_first_order(result):
    c = _case(result, "turning", "convergence_order", "mujoco(dt sweep)")
    assert 0.9 <= c.value <= 1.2 and c.passed and c.tolerance == 0.9 and c.bound == "min"
    errs = sorted((float(x.candidate.split("=")[1].rstrip(")")), x.value) for x in result.records
                  if x.metric == "track_8s_max_abs_m" and x.candidate.startswith("mujoco(dt="))
    assert len(errs) == 5 and errs[0][1] < errs[-1][1] / 10
    # the study's run at the MJCF timestep is the scenario's run: same track error
    assert dict(errs)[5e-5] == _case(result, "turning", "track_8s_max_abs_m").value


def test_whole_turning_run_meets_the_track_aim(result):
    """The headline figure: the floor track over the whole 10 s run, against the 1e-4 m aim."""
    c = _case(result, "turning", "track_max_abs_m")
    assert c.tolerance == scenarios.TRACK_AIM.limit == 1e-4 and c.passed
    assert c.value >= _case(result, "turning", "track_8s_max_abs_m").value


def test_printed_n_variant_detected(result):
    c = _case(result, "turning", "track_8s_max_abs_m", "mujoco")
    bad = [x for x in result.records if x.reference == "analytic:dynamic(printed N)"]
    assert len(bad) == 1 and bad[0].bound == "min" and bad[0].passed
    assert bad[0].value > 1000 * c.value


def test_constraint_violations_small(result):
    assert _case(result, "turning", "side_slip_rate_max_rad_s").value < 1e-6
    assert _case(result, "turning", "spin_rate_max_rad_s").value < 1e-7
    assert _case(result, "turning", "contact_slip_speed_max_m_s").value < 1e-6
    assert _case(result, "turning", "penetration_max_m").value < 2e-6
    # free swing: without the damper preload the release slipped at 7.3e-4 m/s for ~3 ms
    assert _case(result, "free_swing", "contact_slip_speed_max_m_s").value < 2e-5
    assert _case(result, "free_swing", "start_side_slip_preload_rad_s").value > 1e-7
    assert _case(result, "turning", "settle_residual_speed_max_m_s").value < 1e-6
    assert _case(result, "turning", "settle_residual_rate_max_rad_s").value < 1e-6


PREMISES = ("floor_contact_normal_force_min_N", "tangential_to_normal_force_ratio_max",
            "contact_slip_speed_mean_m_s", "side_slip_rate_mean_rad_s")


def test_premises_judged_and_inside(result):
    """Every scenario judges the four premises, each with its reason, all inside for the bundled model."""
    for sc in ("straight", "turning", "kinematic", "free_swing"):
        prem = {r.metric: r for r in result.records if r.scenario == sc and r.reference == "scenario_premise"}
        assert set(prem) == set(PREMISES), sc
        for r in prem.values():
            assert r.premise and r.tolerance is not None and r.note.strip() and r.verdict == "ok", (sc, r)
        assert prem["floor_contact_normal_force_min_N"].bound == "min"
        assert prem["floor_contact_normal_force_min_N"].value > 25.0          # ~ the weight, 29.4 N
        assert prem["tangential_to_normal_force_ratio_max"].tolerance == pytest.approx(0.9)   # 0.9 mu, mu = 1
    # the slip bound is the track budget over the duration: 1e-4 m / 10 s; the mean is below the peak
    slip = [r for r in result.records if r.scenario == "turning" and r.reference == "scenario_premise"
            and r.metric == "contact_slip_speed_mean_m_s"][0]
    assert slip.tolerance == pytest.approx(1e-5)
    assert 0 < slip.value < _case(result, "turning", "contact_slip_speed_max_m_s").value


def _lift_off(sc):
    """u_f = 2 sin^2(pi t / 2) N for 2 s, then u_tau = 0.05 N m (7 s): the shell leaves the floor."""
    law = partial(OpenLoop, {"drive_forward": SineSquaredPulse(2.0, 2.0), "drive_turn": Step(0.05, 2.0)}, 0.01)
    return dataclasses.replace(sc, law=law, t_final=7.0)


def test_premises_flag_lift_off(params):
    """Driven hard, the shell loses floor contact at ~6.5 s: the run is outside the analytic model."""
    sc = _lift_off(SYSTEM.scenarios(params)["turning"])
    runs = {"mujoco": sides.run_mujoco(str(DEFAULT_MODEL), params, sc)}
    recs = harness.judge_all(SYSTEM, sc.name, SYSTEM.premises(params, sc, runs), runs)
    prem = {r.metric: r for r in recs}
    assert all(r.reference == "scenario_premise" and r.premise for r in recs)
    assert prem["floor_contact_normal_force_min_N"].verdict == "outside"
    assert prem["floor_contact_normal_force_min_N"].value == 0.0
    assert prem["contact_slip_speed_mean_m_s"].verdict == "outside"
    assert prem["contact_slip_speed_mean_m_s"].value > 100 * prem["contact_slip_speed_mean_m_s"].tolerance
    m = runs["mujoco"]
    assert m["slip_speed"].max() > 1e-2
    t_lost = (np.flatnonzero(m["contact_count"] == 0)[0] + 1) * m.meta["timestep"]
    assert 6.0 < t_lost < 7.0
    assert f"first below it at t = {t_lost:.4g} s" in prem["floor_contact_normal_force_min_N"].note


def test_premises_flag_slip_on_low_friction(tmp_path):
    """mu = 0.02: the straight roll slips (~5.6e-2 m/s): rolling and cone premises are outside,
    through the harness's law hook (the first second, where the slip peaks at 0.64 s)."""
    path = _write(tmp_path, XML.replace('friction="1.0 0.05 0"', 'friction="0.02 0.05 0"'), "mu002.xml")
    first_second = lambda sc: dataclasses.replace(sc, t_final=1.0)       # noqa: E731
    res = harness.run(SYSTEM, mjcfs=[path], scenarios=["straight"], quick=True, checks=False, law=first_second)
    prem = {r.metric: r for r in res.records if r.reference == "scenario_premise"}
    assert prem["contact_slip_speed_mean_m_s"].verdict == "outside"
    assert 4e-2 < _case(res, "straight", "contact_slip_speed_max_m_s", reference="constraint").value < 8e-2
    assert prem["tangential_to_normal_force_ratio_max"].verdict == "outside"
    assert prem["tangential_to_normal_force_ratio_max"].value == pytest.approx(0.02, rel=1e-6)   # saturated
    assert prem["side_slip_rate_mean_rad_s"].verdict == "ok"
    assert res.outside and not any(r.verdict == "outside" for r in res.records if not r.premise)


def test_kinematic_and_large_rotation(result):
    assert _case(result, "kinematic", "track_max_abs_m").passed
    assert _case(result, "turning", "shell_rotation_total_rad", "analytic:dynamic").value > 2 * np.pi
    # the turning run's contact point passes (within 1e-3 rad) through the chart pole v = pi/2
    assert _case(result, "turning", "chart_v_max_abs_rad", "analytic:dynamic").value > np.pi / 2 - 1e-3
    assert abs(shell_chart(quat_to_mat(scenarios.TURNING_SHELL_QUAT0))[1]) < 1.2      # started well away from it
    # ... and both sides still agree there (global orientation, no chart in either integrator)
    assert _case(result, "turning", "shell_orientation_max_rad", RICHARDSON).passed


def test_vectorized_quaternions():
    rng = np.random.default_rng(5)
    q = rng.normal(size=(6, 4))
    assert np.abs(quats_to_mats(q) - np.array([quat_to_mat(x) for x in q])).max() < 1e-15


def test_chart_v_record_is_the_chart():
    """The record is v of eq. 1 (rest: v = 0), not arcsin of another matrix entry."""
    assert shell_chart(np.eye(3))[1] == pytest.approx(0.0, abs=1e-15)
    assert shell_chart(shell_rotation(0.3, -1.1, 0.4))[1] == pytest.approx(-1.1, rel=1e-12)


RICHARDSON_METRICS = [(sc, m) for sc in ("turning", "free_swing") for m in
                      ("shell_angvel_max_abs_rad_s", "cart_relrate_max_abs_rad_s", "shell_orientation_max_rad",
                       "cart_orientation_max_rad")] + [
    ("turning", "track_8s_max_abs_m"), ("free_swing", "track_max_abs_m"), ("free_swing", "energy_rel_drift_mujoco"),
    ("straight", "shell_x_max_abs_m"), ("straight", "shell_angvel_max_abs_rad_s"), ("straight", "cart_pitch_max_abs_rad")]


@pytest.mark.parametrize("scenario,metric", RICHARDSON_METRICS)
def test_richardson_records_judged(result, scenario, metric):
    c = _case(result, scenario, metric, RICHARDSON)
    assert c.tolerance is not None and c.passed and "0.1 x" in c.note


class _WrongInertia(Sphericle):
    """The Sphericle with the analytic model's I_ux 5 % low (the twin reads the MJCF unchanged)."""

    def load(self, mjcf):
        p = super().load(mjcf)
        ix, iy, iz = p.cart_inertia
        return p.replace(cart_inertia=(0.95 * ix, iy, iz))


def test_richardson_detects_five_percent_inertia_error():
    """A 5 % error in I_ux, at the edge of the step-doubling records' blind band (only the shell
    rate's sees it, barely), is detected sharply by the Richardson records of the turning run and
    of the free swing."""
    res = harness.run(_WrongInertia(), scenarios=["turning", "free_swing"], quick=True, checks=False)
    recs = res.scenarios["turning"].records
    raw = {r.metric: r for r in recs if r.candidate == "mujoco" and r.tolerance is not None and not r.premise}
    rich = {r.metric: r for r in recs if r.candidate == RICHARDSON}
    key = "shell_angvel_max_abs_rad_s"
    assert len(raw) > 3 and all(r.passed for m, r in raw.items() if m != key)   # the blind band
    ratio = lambda r: r.value / r.tolerance  # noqa: E731
    assert ratio(rich[key]) > 2 and ratio(rich[key]) > 2 * ratio(raw[key])
    recs = res.scenarios["free_swing"].records
    rich = {r.metric: r for r in recs if r.candidate == RICHARDSON and r.reference == "analytic:dynamic"}
    assert len(rich) == 5 and all(r.value > 50 * r.tolerance for r in rich.values())


def test_errata_verdicts(result):
    by_item = {r.item: r.verdict for r in result.checks.errata}
    for k in ("M-bar M11", "M-bar M33", "gravity n''", "N N1(1,3)", "N N2(1,3)", "linearized A (12x12)",
              "linearized B", "rank [B AB ... A^11 B]", "eq. 18 controllable / observable"):
        assert by_item[k] == "agrees", k
    for k in ("M-bar: cart inertia", "N_i(j,j) (squared terms)", "eq. 3 g1, 4th entry (v')",
              "F-bar sign of u_f", "xi_4 of eq. 18", "eq. 18 A33 (friction)", "eq. 18 B3"):
        assert by_item[k] == "erratum", k
    assert all(r.verdict in ("agrees", "ocr-noise", "erratum") for r in result.checks.errata)
    assert len(result.checks.errata) == 51


def test_figures_written(result, written, section, report_dir):
    assert len(written) == 5
    for f in written:
        assert f in section.prose
        assert (report_dir / f).stat().st_size > 10_000
    assert result.wall_s < 30.0


def test_section_prose_and_headlines(result, section):
    """Prose without case tables or workplace paths; one headline per scenario, with its anchor."""
    assert "| scenario | reference |" not in section.prose and "Errata" not in section.prose
    assert "/work" not in section.prose and "/tmp" not in section.prose and "../shared" not in section.prose
    assert "Camicia" in section.prose and "models_xml/sphericle.xml" in section.prose
    heads = {h.scenario: h for h in section.headlines}
    assert set(heads) == {"straight", "turning", "kinematic", "free_swing"}
    assert heads["turning"].value == _case(result, "turning", "track_max_abs_m").value
    assert heads["turning"].unit == "m" and heads["turning"].tolerance == 1e-4 and heads["turning"].met
    assert all(h.whole_run and h.anchor_kind == "aim" and h.reason and h.margin < 1 for h in heads.values())
    assert "issue" not in section.prose
    assert all(h.system == "sphericle" and np.isfinite(h.value) and h.anchor for h in heads.values())


def test_parameters_come_from_the_mjcf(tmp_path, params):
    """A variant MJCF (heavier cart, other COM offset and inertia) is followed by the
    analytic side; the default parameters would not match it."""
    text = (XML.replace('<inertial pos="0 0 -0.10" mass="2.0" diaginertia="0.0030 0.0049 0.0067"/>',
                        '<inertial pos="0 0 -0.12" mass="3.0" diaginertia="0.0040 0.0060 0.0050"/>')
            .replace('mass="1.0" diaginertia="0.015 0.015 0.015"', 'mass="1.5" diaginertia="0.0225 0.0225 0.0225"'))
    assert text != XML
    path = str(_write(tmp_path, text, "variant.xml"))
    pv = SYSTEM.load(path)
    assert pv.cart_mass == 3.0 and pv.com_offset == pytest.approx(0.03) and pv.shell_mass == 1.5
    sc = SYSTEM.scenarios(pv)["turning"]
    sc = dataclasses.replace(sc, t_final=3.0, initial={})          # 3 s of the turning input from rest
    m = sides.run_mujoco(path, pv, sc)
    good = sides.run_dynamic(path, pv, sc)
    wrong = sides.run_dynamic(path, params, sc)
    err_good = np.hypot(*(good["xy"] - m["xy"]).T).max()
    err_wrong = np.hypot(*(wrong["xy"] - m["xy"]).T).max()
    # 3 s of the turning input: first-order error c dt with c <~ 1 m/s -> 1e-4 m
    assert err_good < 1e-4
    assert err_wrong > 100 * err_good


def test_registry_interface(tmp_path):
    assert SYSTEM.required_names["body"] == ("shell", "cart")
    assert get_system("sphericle") is SYSTEM and recognise(DEFAULT_MODEL) == "sphericle"
    SYSTEM.load(DEFAULT_MODEL)
    bad = _write(tmp_path, XML.replace('name="drive_turn"', 'name="turn"'))
    with pytest.raises(ModelError, match="drive_turn"):
        SYSTEM.load(bad)
    res = harness.run(SYSTEM, scenarios=["turning"], quick=True, checks=False)
    recs = res.records
    assert not any("dt" in r.candidate or "printed N" in r.reference for r in recs)
    assert recs and all(r.passed for r in recs)
    with pytest.raises(UsageError, match="has no scenario 'backflip'"):
        harness.run(SYSTEM, scenarios=["backflip"])


def test_feedback_law_feeds_both_sides():
    """A feedback law (core DiscretePI on the shell's rate w_sy) is evaluated on each side's own
    state at the hold instants; the two input sequences agree as the states do."""
    def pi(sc):
        return dataclasses.replace(sc, t_final=1.0, law=partial(
            DiscretePI, target=2.0, kp=0.2, ki=0.2, period=0.01, observable="w_sy", output="drive_forward",
            sign=1.0))
    res = harness.run(SYSTEM, scenarios=["straight"], quick=True, checks=False, law=pi)
    runs = res.scenarios["straight"].runs
    assert set(runs) == {"mujoco", "mujoco(2dt)", "analytic:dynamic"}        # no open-loop linear model
    u_a, u_m = runs["analytic:dynamic"].inputs["drive_forward"], runs["mujoco"].inputs["drive_forward"]
    assert u_a[0] == u_m[0] == pytest.approx(0.2 * 2.0 + 0.2 * 2.0 * 0.01) and 0 < np.abs(u_a - u_m).max() < 1e-5
    assert np.all(runs["analytic:dynamic"].inputs["drive_turn"] == 0.0)     # an undriven channel is 0
    assert all(r.verdict in ("ok", "info") for r in res.records)


def test_input_outside_ctrlrange_refused():
    def too_strong(sc):
        return dataclasses.replace(sc, law=partial(OpenLoop, {"drive_forward": Step(10.0), "drive_turn": Zero()}, 0.01))
    with pytest.raises(SimulationError, match="ctrlrange"):
        harness.run(SYSTEM, scenarios=["straight"], quick=True, checks=False, law=too_strong)


# ------------------------------------- compiled backends, rollout twin, studies, animation ----
# (issues 11 and 12: the analytic side compiled, the twin stepped in C, the generic study, the clip)
from analytic.sphericle import compiled as C  # noqa: E402
from crossval.systems.sphericle import stepping  # noqa: E402

#: bound on |compiled - scipy| of every state component over the 10-s turning run: 1e-10,
#: 1/100 of the smallest judged tolerance that involves the analytic run (1e-8: its energy drift,
#: the chart-vs-global kinematic record); measured ~3e-14 (both DOP853 rtol 1e-10, the same restarts)
BACKEND_BOUND = 1e-10


def _random_states(rng, n):
    x = rng.normal(size=(n, 14))
    x[:, 2:6] /= np.linalg.norm(x[:, 2:6], axis=1, keepdims=True)
    x[:, 6:10] /= np.linalg.norm(x[:, 6:10], axis=1, keepdims=True)
    return x


def test_compiled_rhs_equals_numpy_rhs(params):
    """The generated numba right-hand sides compute the numpy ones (LDL^T against LAPACK's LU:
    rounding only), the printed-N variant too, and eq. 3 in both forms."""
    rng = np.random.default_rng(11)
    p = C.parameter_vector(params)
    out = np.empty(14)
    for printed in (False, True):
        f, g = dyn.make_rhs(params, printed), C.dynamic_rhs(printed)
        for x in _random_states(rng, 30):
            u = rng.normal(size=2)
            g(0.0, x, u, p, out)
            ref = f(0.0, x, u)
            assert np.abs(out - ref).max() <= 1e-12 * np.abs(ref).max()
    assert not np.allclose(out, dyn.make_rhs(params, False)(0.0, x, u))      # the variant differs
    rho, o7, o6 = params.shell_radius, np.empty(7), np.empty(6)
    for _ in range(20):
        s, q, u = rng.normal(size=7), rng.uniform(-1.2, 1.2, 6), rng.normal(size=2)
        C.kinematic_rhs("global")(0.0, s, u, np.array([rho]), o7)
        C.kinematic_rhs("chart")(0.0, q, u, np.array([rho]), o6)
        assert np.abs(o7 - K.global_rhs(0.0, s, u, rho)).max() <= 1e-13 * max(1.0, np.abs(o7).max())
        assert np.abs(o6 - K.chart_rhs(0.0, q, u, rho)).max() <= 1e-13 * max(1.0, np.abs(o6).max())


def test_compiled_and_scipy_backends_agree(params):
    """The 10-s turning run on both backends: every state component within BACKEND_BOUND; the
    compiled run with a law (period by period) is bit-identical to the same inputs as an array."""
    sc = SYSTEM.scenarios(params)["turning"]
    x0 = twin.nominal_state(sc.initial)
    held = sides._model_inputs(held_samples(sc.law(), sc.periods), sides._columns(sc.law()))
    a, ua, ma = dyn.simulate(params, x0, held, sc.hold_period, backend="compiled")
    b, ub, mb = dyn.simulate(params, x0, held, sc.hold_period, backend="scipy")
    assert ma["backend"] == "compiled" and mb["backend"] == "scipy" and np.array_equal(ua, ub)
    diff = np.abs(a - b).max()
    assert 0 < diff < BACKEND_BOUND
    c, uc, _ = dyn.simulate(params, x0, lambda k, t, x: held[k], sc.hold_period, sc.periods)
    assert np.array_equal(a, c) and np.array_equal(ua, uc)
    assert np.abs(np.linalg.norm(a[:, 2:6], axis=1) - 1).max() < 1e-15
    # kinematic model, global form (quaternion) and chart
    q0, n = np.array([0.1, -0.2, 0.7, -0.8, 0.5, 0.9]), 300
    u1, u2 = np.full(n, 0.1), np.linspace(-0.3, 0.3, n)
    kc, ks = (K.integrate_global(q0, u1, u2, 0.01, params.shell_radius, backend=bk) for bk in ("compiled", "scipy"))
    assert np.abs(kc["quat"] - ks["quat"]).max() < BACKEND_BOUND and np.abs(kc["xy"] - ks["xy"]).max() < BACKEND_BOUND
    with pytest.raises(ValueError, match="backend"):
        dyn.simulate(params, x0, held, sc.hold_period, backend="fortran")


def test_energy_series_equals_symbolic_energy(params):
    """T + V from the bodies' velocities (numpy) against the derivation's symbolic energy."""
    x = _random_states(np.random.default_rng(12), 40)
    e_sym = np.array([dyn.energy(s, params) for s in x])
    assert np.abs(dyn.energy_series(x, params) - e_sym).max() <= 1e-13 * np.abs(e_sym).max()


def test_disk_cached_derivations_equal_fresh_ones(params):
    """What the disk cache returns (srepr read back) evaluates as a fresh derivation does,
    at seeded random values (no simplify)."""
    rng = np.random.default_rng(13)
    fresh = L.derive_longitudinal()
    cached = L.longitudinal_symbolic()
    syms = sorted(fresh["A_force"].free_symbols | fresh["A_acc"].free_symbols | {fresh["mu"]}, key=str)
    for _ in range(3):
        sub = {s: float(rng.uniform(0.1, 2.0)) for s in syms}
        for k in ("A_acc", "B_acc", "A_force", "B_force"):
            assert np.allclose(np.array(fresh[k].xreplace(sub), float), np.array(cached[k].xreplace(sub), float),
                               rtol=1e-13, atol=0)
    kf, kc = D._kane(None), D.kane_symbolic()
    sub = {s: float(rng.normal()) for s in list(kf["R"]) + list(kf["nu"])}
    sub.update({s: float(rng.uniform(0.1, 2.0)) for s in kf["params"]})
    for k in ("Mbar", "n1", "n2"):
        assert np.allclose(np.array(kf[k].xreplace(sub), float), np.array(kc[k].xreplace(sub), float),
                           rtol=1e-13, atol=1e-15)


def _without_sensor():
    import mujoco
    spec = mujoco.MjSpec.from_file(str(DEFAULT_MODEL))
    spec.delete(spec.sensor("floor_contact"))
    return spec.compile()


def test_rollout_engine_equals_stepping_loop(params, monkeypatch):
    """The twin through mujoco.rollout and its contact sensor, and through mj_step + mj_contactForce
    (the MJCF without the sensor): every signal and per-step diagnostic bit-identical, open-loop
    (in chunks of 7 periods here, the last one shorter) and with a feedback law (period by period)."""
    monkeypatch.setattr(stepping, "CHUNK_STEPS", 730)
    sc = dataclasses.replace(SYSTEM.scenarios(params)["turning"], t_final=2.0)
    pi = dataclasses.replace(sc, t_final=0.5, law=partial(DiscretePI, target=2.0, kp=0.2, ki=0.2, period=0.01,
                                                           observable="w_sy", output="drive_forward", sign=1.0))
    plain = _without_sensor()
    assert stepping.contact_sensor(plain) is None and stepping.contact_sensor(load_model(DEFAULT_MODEL)) == 0
    for s in (sc, pi):
        a = twin.simulate(load_model(DEFAULT_MODEL), DEFAULT_MODEL, params, s.law(), s.t_final, s.initial)
        b = twin.simulate(plain, DEFAULT_MODEL, params, s.law(), s.t_final, s.initial)
        assert a.meta["engine"] == "rollout" and b.meta["engine"] == "loop"
        for k in list(b.signals) + list(b.diagnostics):
            assert np.array_equal(a[k], b[k]), k
        assert all(np.array_equal(a.inputs[k], b.inputs[k]) for k in b.inputs)
        assert a["normal_force"].min() > 25.0 and np.all(a["contact_count"] == 1)


def test_contact_sensor_other_geom_order_not_used():
    """A contact sensor listing the shell first reports the tangential force with the other sign
    than mj_contactForce: the twin does not read it (it steps with the loop engine)."""
    import mujoco
    spec = mujoco.MjSpec.from_file(str(DEFAULT_MODEL))
    s = spec.sensor("floor_contact")
    s.objname, s.refname = "shell_surface", "floor"
    assert stepping.contact_sensor(spec.compile()) is None


def test_twin_state_mapping_round_trip(params):
    """qpos_from_state inverts state_from (the ghost is put into the model by this mapping)."""
    sc = dataclasses.replace(SYSTEM.scenarios(params)["free_swing"], t_final=0.5)
    m = sides.run_mujoco(str(DEFAULT_MODEL), params, sc)
    model = load_model(DEFAULT_MODEL)
    for qpos, s in zip(m["qpos"][::10], np.hstack([m["xy"], m["shell_quat"], m["cart_quat"], m["nu"]])[::10]):
        back = twin.qpos_from_state(model, s, qpos[2])
        assert np.abs(back - qpos).max() < 1e-14
    assert np.abs(twin.initial_state(DEFAULT_MODEL, params, sc.initial) - twin.nominal_state(sc.initial)).max() < 1e-12


def test_generic_convergence_study(params):
    """The harness's timestep study on the Sphericle (simulate_twin, simulate_reference): the first
    second of the turning run converges at first order in dt."""
    from crossval.core.studies import ConvergenceSpec, convergence_study
    sc = dataclasses.replace(SYSTEM.scenarios(params)["turning"], t_final=1.0)
    spec = ConvergenceSpec(sc, (1e-3, 5e-4, 2.5e-4), ("implicitfast",), "xy", "side_slip_rate")
    points, orders = convergence_study(SYSTEM, params, DEFAULT_MODEL, spec)
    assert len(points) == 3 and 0.9 <= orders["implicitfast"] <= 1.2
    errs = [p.error for p in points]
    assert errs[0] > errs[1] > errs[2] > 0 and max(p.device for p in points) < 1e-5
    ref = SYSTEM.simulate_reference(params, sc)
    assert ref.label == sides.ANALYTIC and len(ref.time) == sc.periods + 1


def test_animation_of_the_turning_run(result):
    """The clip's data: the twin's qpos, the analytic run put into the same model (only the cart
    ghosted), the track difference, a camera on the shell; one frame renders."""
    assert SYSTEM.animated_scenario == "turning"
    spec = SYSTEM.animation(result, "turning")
    runs = result.scenarios["turning"].runs
    ref, tw = runs[sides.ANALYTIC], runs[sides.MUJOCO]
    idx = np.searchsorted(ref.time, spec.times)
    assert 250 <= len(spec.times) <= 350 and np.allclose(ref.time[idx], spec.times)
    assert np.array_equal(spec.twin_qpos, tw["qpos"][idx])
    back = np.array([twin.state_from(q, np.zeros(9))[:10] for q in spec.ghost_qpos])
    assert np.abs(back[:, :2] - ref["xy"][idx]).max() < 1e-15
    assert np.abs(np.abs(np.sum(back[:, 6:10] * ref["cart_quat"][idx], 1)) - 1).max() < 1e-12
    assert np.array_equal(spec.difference, np.hypot(*(tw["xy"][idx] - ref["xy"][idx]).T))
    assert spec.options["ghost_bodies"] == ("cart",) and callable(spec.options["camera"])
    assert np.allclose(spec.options["camera"](spec.twin_qpos[-1])["lookat"][:2], tw["xy"][idx[-1]], atol=1e-12)
    from crossval.core.animate import FrameRenderer
    with FrameRenderer(spec.model, width=240, height=180, **spec.options) as fr:
        rgb = fr.render(spec.twin_qpos[0], spec.ghost_qpos[0]).copy()
        cart = fr.ghost_mask(spec.twin_qpos[0])          # where the twin's own cart is
    assert rgb.shape == (180, 240, 3) and rgb.std() > 5
    # the first frame: the ghost coincides with the twin's cart, and its outline shows on it
    colour = np.round(np.asarray(spec.options["ghost_rgba"][:3]) * 255)
    ghost = np.abs(rgb.astype(int) - colour).max(-1) <= 3
    assert ghost.sum() > 30 and (ghost & cart).sum() > 10


def test_every_judged_max_record_is_held_against_what_it_bounds(result):
    """Each judged "max" comparison of a position, rate or orientation carries the magnitude of
    what it bounds (the reference's motion), far above its tolerance; the same record with a
    tolerance at that magnitude fails, saying so. The energy drifts, which should stay zero,
    have none."""
    unscaled = set()
    for name, res in result.scenarios.items():
        for c in SYSTEM.comparisons(result.params, res.scenario, res.runs):
            if c.tolerance.limit is None or c.tolerance.bound != "max":
                continue
            if c.scale is None:
                unscaled.add(c.metric)
                continue
            scale = c.scale(res.runs)
            assert np.isfinite(scale) and scale > 10 * c.tolerance.limit, (name, c.metric, scale)
            loose = dataclasses.replace(c, tolerance=dataclasses.replace(c.tolerance, limit=scale))
            (rec,) = harness.judge_all(SYSTEM, name, [loose], res.runs)
            assert not rec.passed and "not below the quantity it bounds" in rec.note
    assert unscaled <= {"energy_rel_drift_analytic", "energy_rel_drift_mujoco"}, sorted(unscaled)
