"""The compiled zero-order-hold integrator (analytic.held) and its code cache.

Exact solutions (harmonic oscillator, a linear system under a held input via
the matrix exponential of the augmented system), RK4's observed order, the
step-for-step identity with scipy's Fortran-derived codes on the same right-hand
side, agreement with ``analytic.shell_pendulum.simulate`` (scipy, lambdified
rhs), loud failures, and the cache's key and integrity rules.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import ode
from scipy.linalg import expm

from analytic.held import HeldIntegrationError, PeriodIntegrator, integrate_held, integrate_period
from analytic.held import codegen, store
from analytic.held.tableaus import DOP853, DOPRI5

X, V, Y, U, W, C = sp.symbols("x v y u w c", real=True)
MJCF = "models_xml/shell_pendulum.xml"
T_PULSE = 1e-3                 # hold period of the shell-pendulum scenarios [s]


@pytest.fixture(scope="module")
def oscillator():
    """x'' = -w^2 x - c x' + u, state (x, v), params (w, c)."""
    return codegen.compile_rhs([V, -W**2 * X - C * V + U], [X, V], [U], [W, C], tag="test_osc")


def _zoh_exact(A, B, x0, u_held, T):
    """Exact ZOH samples of x' = A x + B u: exp([[A, B], [0, 0]] T) (Van Loan)."""
    n, m = B.shape
    M = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * T)
    Ad, Bd = M[:n, :n], M[:n, n:]
    out = [np.asarray(x0, float)]
    for u in u_held:
        out.append(Ad @ out[-1] + Bd @ u)
    return np.array(out)


# -- tableaus ----------------------------------------------------------------------------
def test_tableaus_are_scipys():
    from scipy.integrate._ivp import dop853_coefficients as ref
    from scipy.integrate._ivp.rk import RK45
    s = DOP853.stages
    assert np.array_equal(DOP853.a[:s + 1, :s], ref.A[:s + 1, :s])
    assert np.array_equal(DOP853.b, ref.B) and np.array_equal(DOP853.c, ref.C[:s])
    assert np.array_equal(DOP853.e3, ref.E3) and np.array_equal(DOP853.e5, ref.E5)
    assert np.allclose(DOPRI5.a[:6, :5], RK45.A, rtol=0, atol=1e-16)
    assert np.allclose(DOPRI5.b, RK45.B, rtol=0, atol=1e-16)
    assert np.allclose(DOPRI5.e5, -RK45.E, rtol=0, atol=1e-16)   # Hairer's sign convention
    for tab in (DOP853, DOPRI5):     # consistency: rows of a sum to c, weights to 1
        s = tab.stages
        assert np.allclose(tab.a[:s, :s].sum(axis=1), tab.c, rtol=0, atol=1e-14)
        assert abs(tab.b.sum() - 1.0) < 1e-14


# -- exact solutions ---------------------------------------------------------------------
@pytest.mark.parametrize("method,bound", [("dop853", 10.0), ("dopri5", 20.0)])
@pytest.mark.parametrize("tol", [1e-6, 1e-9, 1e-12])
def test_harmonic_oscillator_within_a_few_tolerances(oscillator, method, tol, bound):
    """Global error over 10 s (10 restarts, 3 oscillations) within ``bound * tol``.

    Reason for the bound: the controller keeps each local error below tol (atol =
    rtol = tol, |x|, |v| <= 2); over the run these add up to a few tol (measured:
    DOP853 2.8-4.3 tol, DOPRI5 8-8.8 tol).  A broken error estimate or step
    control misses it by orders of magnitude.
    """
    n, T, w = 10, 1.0, 2.0
    counts: dict = {}
    st = integrate_held(oscillator, [1.0, 0.0], np.zeros((n, 1)), [w, 0.0], T, method,
                        rtol=tol, atol=tol, counts=counts)
    t = np.arange(n + 1) * T
    exact = np.c_[np.cos(w * t), -w * np.sin(w * t)]
    assert np.abs(st - exact).max() < bound * tol
    assert counts["naccept"] >= 2 * n         # several steps per period: the control ran


@pytest.mark.parametrize("method,settings,bound", [
    ("dop853", dict(rtol=1e-10, atol=1e-10), 1e-9),
    ("dopri5", dict(rtol=1e-6, atol=1e-10, max_step=1e-3, first_step=1e-6), 1e-11),
    ("rk4", dict(substeps=100), 2e-9),
])
def test_linear_system_matches_exact_zoh(oscillator, method, settings, bound):
    """Held random inputs on a damped oscillator vs the exact ZOH solution.

    Bounds: 10 x tol for DOP853 (see the oscillator test; measured 1.2e-10); the
    ODE45 setting's MaxStep 1e-3 s forces far smaller steps than its rtol asks, so
    the error is set by h^5 (measured 8.2e-13, bound about 10x that); RK4 with
    h = 0.005 s: global error ~ K h^4, measured 6.9e-10 (1.1e-8 at h = 0.01 s).
    """
    rng = np.random.default_rng(20260101)
    n, T, w, c = 20, 0.5, 2.0, 0.3
    u = rng.uniform(-1.0, 1.0, (n, 1))
    A = np.array([[0.0, 1.0], [-w**2, -c]])
    exact = _zoh_exact(A, np.array([[0.0], [1.0]]), [1.0, 0.0], u, T)
    st = integrate_held(oscillator, [1.0, 0.0], u, [w, c], T, method, **settings)
    assert np.abs(st - exact).max() < bound


def test_rk4_observed_order_is_four(oscillator):
    """Halving the step divides the error by 2^4 (observed order 4.00 +- 0.1)."""
    rng = np.random.default_rng(7)
    n, T, w, c = 20, 0.1, 2.0, 0.3
    u = rng.uniform(-1.0, 1.0, (n, 1))
    exact = _zoh_exact(np.array([[0.0, 1.0], [-w**2, -c]]), np.array([[0.0], [1.0]]),
                       [1.0, 0.0], u, T)
    errs = [np.abs(integrate_held(oscillator, [1.0, 0.0], u, [w, c], T, "rk4", substeps=s)
                   - exact).max() for s in (2, 4, 8)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 4.0) < 0.1), orders


def test_period_stepper_equals_held_loop(oscillator):
    """The per-period entry (feedback loops) reproduces the open-loop kernel bit for bit."""
    rng = np.random.default_rng(3)
    n, T = 30, 0.2
    u = rng.uniform(-1.0, 1.0, (n, 1))
    kw = dict(rtol=1e-6, atol=1e-10, max_step=0.05, first_step=1e-4)
    ref = integrate_held(oscillator, [0.3, -0.1], u, [2.0, 0.3], T, "dopri5", **kw)
    step = PeriodIntegrator(oscillator, [2.0, 0.3], T, "dopri5", **kw)
    x = ref[0].copy()
    for k in range(n):
        x = step.step(x, u[k], k)
        assert np.array_equal(x, ref[k + 1])
    one = integrate_period(oscillator, ref[5], u[5], [2.0, 0.3], 5 * T, T, "dopri5", **kw)
    assert np.array_equal(one, ref[6])


# -- loud failures -----------------------------------------------------------------------
def test_blow_up_and_nan_raise_naming_the_time():
    blow = codegen.compile_rhs([X**2], [X], [U], [W], tag="test_blow")      # x = 1/(1 - t)
    with pytest.raises(HeldIntegrationError, match=r"dop853 integration failed at t=") as err:
        integrate_held(blow, [1.0], np.zeros((20, 1)), [0.0], 0.1, "dop853", rtol=1e-10,
                       atol=1e-12)
    assert 0.9 <= err.value.time <= 1.0 + 1e-12
    root = codegen.compile_rhs([sp.Integer(-1), sp.sqrt(X)], [X, Y], [U], [W], tag="test_nan")
    for method, kw in (("dop853", dict(rtol=1e-10, atol=1e-12)), ("rk4", dict(substeps=3))):
        with pytest.raises(HeldIntegrationError, match="non-finite") as err:
            integrate_held(root, [0.35, 0.0], np.zeros((20, 1)), [0.0], 0.1, method, **kw)
        assert 0.2 <= err.value.time <= 0.35     # sqrt(x) turns nan at x < 0, t > 0.35 s


def test_step_budget_and_bad_arguments_are_refused(oscillator):
    with pytest.raises(HeldIntegrationError, match="max_steps") as err:
        integrate_held(oscillator, [1.0, 0.0], np.zeros((3, 1)), [2.0, 0.0], 0.01, "dopri5",
                       rtol=1e-6, atol=1e-10, first_step=1e-6, max_steps=3)
    assert err.value.period_index == 0 and 0.0 < err.value.time < 0.01
    with pytest.raises(ValueError, match="rtol"):
        integrate_held(oscillator, [1.0, 0.0], np.zeros((3, 1)), [2.0, 0.0], 0.01, "dop853")
    with pytest.raises(ValueError, match="substeps"):
        integrate_held(oscillator, [1.0, 0.0], np.zeros((3, 1)), [2.0, 0.0], 0.01, "rk4")
    with pytest.raises(ValueError, match="u_held"):
        integrate_held(oscillator, [1.0, 0.0], np.full((3, 1), np.nan), [2.0, 0.0], 0.01,
                       "dop853", rtol=1e-8, atol=1e-8)
    with pytest.raises(TypeError, match="numba dispatcher"):
        integrate_held(lambda t, x, u, p, out: None, [1.0, 0.0], np.zeros((3, 1)), [2.0, 0.0],
                       0.01, "dop853", rtol=1e-8, atol=1e-8)


# -- the shell pendulum: scipy vs compiled -----------------------------------------------
@pytest.fixture(scope="module")
def shell():
    import mujoco

    from crossval.systems.shell_pendulum.model import read_params
    params, _ = read_params(mujoco.MjModel.from_xml_path(MJCF), MJCF)
    return params


def _pulse_law():
    from crossval.core.signals import OpenLoop, RaisedCosinePulse
    return OpenLoop({"motor_torque": RaisedCosinePulse(1.0, 5.0)}, T_PULSE)


@pytest.mark.parametrize("setting", ["tight", "ode45"])
def test_step_for_step_identical_to_scipy_on_the_same_rhs(shell, setting):
    """scipy's dop853/dopri5 driven by the compiled rhs vs the compiled loop, 10 s pulse.

    Same algorithm, same step sequence, same arithmetic: measured bitwise equal;
    the bound 1e-14 (relative to the state's size) leaves room only for a compiler's
    different operation order, not for any difference of the method or its control.
    """
    from analytic.shell_pendulum.compiled import compiled_rhs, parameter_vector
    from analytic.shell_pendulum.numeric import numeric_model
    from analytic.shell_pendulum.simulate import SETTINGS
    s = SETTINGS[setting]
    rhs, p = compiled_rhs("C"), parameter_vector(numeric_model("C", shell))
    law = _pulse_law()
    n = 10_000
    tau = np.array([law(k, k * T_PULSE, {})[0] for k in range(n)])

    def f(t, x, u):
        out = np.empty(4)
        rhs(t, x, u, p, out)
        return out
    later = min(T_PULSE, s.max_step) if s.max_step else T_PULSE
    make = lambda h: ode(f).set_integrator(s.method, rtol=s.rtol, atol=s.atol,  # noqa: E731
                                           max_step=s.max_step, first_step=h, nsteps=10**6)
    solver, y, ref = make(s.first_step or later), np.zeros(4), [np.zeros(4)]
    for k in range(n):
        if k == 1:
            solver = make(later)
        solver.set_initial_value(y, k * T_PULSE).set_f_params(np.array([tau[k]]))
        y = solver.integrate(k * T_PULSE + T_PULSE)
        ref.append(y)
    st = integrate_held(rhs, np.zeros(4), tau[:, None], p, T_PULSE, s.method, rtol=s.rtol,
                        atol=s.atol, first_step=s.first_step, max_step=s.max_step)
    assert np.abs(st - np.array(ref)).max() <= 1e-14 * np.abs(st).max()


@pytest.mark.parametrize("excess,setting", [(False, "tight"), (True, "ode45")])
def test_agrees_with_simulate(shell, excess, setting):
    """Formulation C, 10 s raised-cosine pulse: ball position within 1e-10 m of simulate().

    The two differ only in how the rhs is printed (lambdify vs codegen, different
    rounding); measured 2.4e-13 m (plain, tight) and 4.9e-13 m (excess, ode45).
    """
    from analytic.shell_pendulum.compiled import simulate_compiled
    from analytic.shell_pendulum.numeric import numeric_model
    from analytic.shell_pendulum.simulate import SETTINGS, observation, simulate
    model = numeric_model("C", shell, excess)
    ref = simulate(model, _pulse_law(), 10.0, SETTINGS[setting])
    run = simulate_compiled(model, _pulse_law(), 10.0, SETTINGS[setting])
    S = model.formulation.S
    obs = observation((run.states[:, :2] @ S.T).T, (run.states[:, 2:] @ S.T).T, 0.0,
                      shell.shell_radius)
    assert np.abs(obs["ball_position"] - ref.outputs["ball_position"]).max() < 1e-10
    assert np.array_equal(run.torque, ref.torque)
    held = simulate_compiled(model, run.torque, 10.0, SETTINGS[setting], period=T_PULSE)
    assert np.array_equal(held.states, run.states)


def test_feedback_law_agrees_with_simulate(shell):
    """Discrete PI on the ball rate, 10 s: states within 1e-10 of simulate() (measured 9e-12
    over 30 s); the law sees the same observations, so the torques agree as closely."""
    from analytic.shell_pendulum.compiled import simulate_compiled
    from analytic.shell_pendulum.numeric import numeric_model
    from analytic.shell_pendulum.simulate import TIGHT, simulate
    from crossval.core.signals import DiscretePI
    model = numeric_model("C", shell)
    law = DiscretePI(-5.0, 0.1, 0.3, 5e-3, "ball_rate", "motor_torque", sign=-1.0)
    ref = simulate(model, law, 10.0, TIGHT)
    run = simulate_compiled(model, law, 10.0, TIGHT)
    assert np.abs(run.states - ref.meta["states"]).max() < 1e-10
    assert np.abs(run.torque - ref.torque).max() < 1e-10


def test_compiled_rhs_equals_lambdified_for_every_formulation(shell):
    """Each generated rhs vs numeric.state_derivative_function at seeded random states."""
    from analytic.shell_pendulum.compiled import compiled_rhs, parameter_vector
    from analytic.shell_pendulum.formulations import FORMULATIONS
    from analytic.shell_pendulum.numeric import numeric_model, state_derivative_function
    rng = np.random.default_rng(20260101)
    for name in FORMULATIONS:
        for excess in (False, True):
            model = numeric_model(name, shell, excess)
            rhs, p = compiled_rhs(name), parameter_vector(model)
            f = state_derivative_function(name)
            for _ in range(5):
                x = rng.uniform(-3.0, 3.0, 4)
                tau = rng.uniform(-2.0, 2.0)
                out = np.empty(4)
                rhs(0.0, x, np.array([tau]), p, out)
                ref = np.array(f(0.0, x, tau, *p), float)
                assert np.allclose(out, ref, rtol=1e-12, atol=1e-12), (name, excess)


# -- the cache ---------------------------------------------------------------------------
def test_cache_location_rules(monkeypatch, tmp_path):
    monkeypatch.setenv(store.ENV_VAR, str(tmp_path / "mine"))
    assert store.cache_dir() == tmp_path / "mine"
    monkeypatch.delenv(store.ENV_VAR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert store.cache_dir() == tmp_path / "xdg" / "rolling-crossval"


def test_cache_hit_miss_and_corruption(monkeypatch, tmp_path):
    monkeypatch.setenv(store.ENV_VAR, str(tmp_path))
    calls = []

    def build():
        calls.append(1)
        return "value = 1\n"
    first = store.cached("key A", build, tag="t")
    again = store.cached("key A", build, tag="t")
    assert first.built and not again.built and again.text == "value = 1\n" and len(calls) == 1
    other = store.cached("key B", build, tag="t")
    assert other.path != first.path and other.built
    # a corrupted body fails its hash check and is rebuilt, never served
    raw = first.path.read_text()
    first.path.write_text(raw.replace("value = 1", "value = 2"))
    fixed = store.cached("key A", build, tag="t")
    assert fixed.built and fixed.text == "value = 1\n" and len(calls) == 3
    first.path.write_text("garbage without header")
    assert store.cached("key A", build, tag="t").built
    assert not list(tmp_path.glob("*.tmp"))           # atomic writes leave no temporaries


def test_changed_expression_gives_new_key_and_code(monkeypatch, tmp_path):
    monkeypatch.setenv(store.ENV_VAR, str(tmp_path))
    args = ([X], [U], [W])
    k1 = codegen.rhs_key_source([-W * X + U], *args)
    k2 = codegen.rhs_key_source([-W * X + 2 * U], *args)
    assert store.key_of(k1) != store.key_of(k2)
    f1 = codegen.compile_rhs([-W * X + U], *args, tag="tchg")
    f2 = codegen.compile_rhs([-W * X + 2 * U], *args, tag="tchg")
    out1, out2 = np.empty(1), np.empty(1)
    f1(0.0, np.array([1.0]), np.array([1.0]), np.array([3.0]), out1)
    f2(0.0, np.array([1.0]), np.array([1.0]), np.array([3.0]), out2)
    assert out1[0] == -2.0 and out2[0] == -1.0
    assert len(list(tmp_path.glob("tchg_*.py"))) == 2
    with pytest.raises(ValueError, match="symbols"):
        codegen.rhs_source([X * Y], [X], [U], [W])


def test_shell_pendulum_key_covers_the_derivation():
    """The cache key of a generated formulation contains the derivation's source text,
    so editing it can never serve stale code."""
    import inspect

    from analytic.shell_pendulum import compiled, derivation, numeric
    key = compiled._key_source("C")
    assert inspect.getsource(derivation) in key and inspect.getsource(numeric) in key
    assert store.key_of(key) != store.key_of(compiled._key_source("D"))
