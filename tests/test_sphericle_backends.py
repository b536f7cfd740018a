"""Tests of the Sphericle's fast paths: the compiled right-hand side and held integration
against scipy's, the disk-cached derivations, the rollout twin against the stepping loop, the
twin's state map and the generic convergence study."""
from __future__ import annotations

import dataclasses
from functools import partial


import numpy as np
import pytest

from analytic.sphericle import derivation as D
from analytic.sphericle import dynamics as dyn
from analytic.sphericle import kinematics as K
from analytic.sphericle import linear as L
from crossval.core.mjcf import load_model
from crossval.core.signals import DiscretePI, held_samples
from crossval.systems.sphericle import SYSTEM, sides, twin

from sphericle_common import DEFAULT_MODEL  # noqa: E402
import sphericle_common  # noqa: E402

params = sphericle_common.params          # the shared fixture: SYSTEM.load of the bundled file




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
