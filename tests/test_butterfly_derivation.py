"""Butterfly robot: the derivation (models 1 and 2, energy, the traction limits) and its
numeric backends and generated-code cache.

Public contract only: ``SYSTEM`` and the public functions of ``analytic/butterfly`` and
``crossval/systems/butterfly``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

from analytic.butterfly import excess, reduced, sliding, thesis, traction
from analytic.zoh import FixedRK4, integrate_held
from crossval.core.signals import OpenLoop, SinePulse
from crossval.systems.butterfly import SYSTEM


from butterfly_common import OUT, RHO, RNG_SEED  # noqa: E402
import butterfly_common  # noqa: E402

params = butterfly_common.params          # the shared fixture: SYSTEM.load of the bundled file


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
