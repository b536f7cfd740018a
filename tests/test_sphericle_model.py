"""Tests of the Sphericle's analytic side and its MJCF: the parameters read from the file and
loud failures on bad MJCF, the derivation, kinematics, energy, the linear models and the
scenario inputs."""
from __future__ import annotations



import numpy as np
import pytest

from analytic.sphericle import derivation as D
from analytic.sphericle import dynamics as dyn
from analytic.sphericle import kinematics as K
from analytic.sphericle import linear as L
from analytic.sphericle import paper
from analytic.sphericle.rotations import (cart_chart, cart_rotation, mat_to_quat, quat_to_mat,
                                          rotation_angle, shell_chart, shell_rotation)
from crossval.core import harness
from crossval.core.errors import ModelError, OutsideAnalyticModel, SimulationError
from crossval.core.mjcf import load_model
from crossval.core.signals import OpenLoop, SineSquaredPulse, Step, held_samples
from crossval.systems.sphericle import SYSTEM, checks, scenarios, twin

from sphericle_common import DEFAULT_MODEL, XML, ptuple  # noqa: E402
import sphericle_common  # noqa: E402

params = sphericle_common.params          # the shared fixture: SYSTEM.load of the bundled file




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
