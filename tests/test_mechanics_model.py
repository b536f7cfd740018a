"""analytic.mechanics: sympy.physics.mechanics models to numeric code, on textbook systems.

Known answers (SI units):
* simple pendulum (mass m at length l, torque tau at the pivot):
  theta'' = -(g/l) sin(theta) + tau / (m l^2);
* ball (mass m, radius r, inertia I_c = k m r^2) rolling without slip on a plane
  inclined by alpha, pushed down the slope by a force F at its centre:
  a = (g sin(alpha) + F/m) / (1 + k) down the slope, no sideways acceleration,
  constant spin about the normal, omega_y = v_x / r, omega_x = -v_y / r;
* the example's ball on a turntable spinning at Omega(t):
  (1 + 1/k) a = Omega z x v + dOmega/dt z x p.
Everything is checked at seeded random states and parameters.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from sympy.physics import mechanics as me

from analytic.mechanics import MechanicsModel

RTOL = 1e-11   # lambdified double-precision arithmetic on O(1)-O(100) values
ROOT = Path(__file__).resolve().parents[1]


def _pendulum_kane():
    th, om = me.dynamicsymbols("theta omega")
    tau = me.dynamicsymbols("tau")
    m, l, g = sp.symbols("m l g", positive=True)
    n_frame = me.ReferenceFrame("N")
    arm = n_frame.orientnew("A", "Axis", (th, n_frame.z))
    arm.set_ang_vel(n_frame, om * n_frame.z)
    pivot = me.Point("O")
    pivot.set_vel(n_frame, 0)
    bob = pivot.locatenew("P", -l * arm.y)
    bob.v2pt_theory(pivot, n_frame, arm)
    particle = me.Particle("p", bob, m)
    kane = me.KanesMethod(n_frame, [th], [om], kd_eqs=[th.diff() - om])
    kane.kanes_equations([particle], [(bob, -m * g * n_frame.y), (arm, tau * n_frame.z)])
    offset = bob.pos_from(pivot)
    outputs = {"bob_x": offset.dot(n_frame.x), "bob_y": offset.dot(n_frame.y)}
    return kane, th, om, (m, l, g), tau, outputs


def _pendulum_closed_form(x, tau, p):
    m, l, g = p
    return np.array([x[1], -g / l * np.sin(x[0]) + tau / (m * l**2)])


def _incline_kane(belt: bool = False):
    """Ball on an incline; with ``belt`` the plane's surface moves down the slope at c t."""
    x, y = me.dynamicsymbols("x y")
    vx, vy, wx, wy, wz = me.dynamicsymbols("v_x v_y omega_x omega_y omega_z")
    force = me.dynamicsymbols("F")
    m, r, i_c, g, alpha, c = sp.symbols("m r I_c g alpha c", positive=True)
    t = me.dynamicsymbols._t
    plane = me.ReferenceFrame("A")          # x down the slope, z normal to the plane
    ball_frame = me.ReferenceFrame("B")
    ball_frame.set_ang_vel(plane, wx * plane.x + wy * plane.y + wz * plane.z)
    origin = me.Point("O")
    origin.set_vel(plane, 0)
    centre = origin.locatenew("C", x * plane.x + y * plane.y + r * plane.z)
    centre.set_vel(plane, vx * plane.x + vy * plane.y)
    contact = centre.locatenew("P", -r * plane.z)
    contact.v2pt_theory(centre, plane, ball_frame)
    belt_speed = c * t if belt else 0
    cons = [contact.vel(plane).dot(plane.x) - belt_speed, contact.vel(plane).dot(plane.y)]
    ball = me.RigidBody("ball", centre, ball_frame, m,
                        (me.inertia(plane, i_c, i_c, i_c), centre))
    gravity = m * g * (sp.sin(alpha) * plane.x - sp.cos(alpha) * plane.z)
    kane = me.KanesMethod(plane, [x, y], [vx, vy, wz], kd_eqs=[x.diff() - vx, y.diff() - vy],
                          u_dependent=[wx, wy], velocity_constraints=cons)
    kane.kanes_equations([ball], [(centre, gravity + force * plane.x)])
    params = (m, r, i_c, g, alpha) + ((c,) if belt else ())
    return kane, (x, y), (vx, vy, wz), (wx, wy), params, force


def _random_ball_params(rng):
    m, r = rng.uniform(0.1, 5.0), rng.uniform(0.01, 0.5)
    return np.array([m, r, rng.uniform(0.1, 1.0) * m * r**2, 9.81, rng.uniform(0.05, 1.2)])


def test_kane_pendulum_matches_closed_form_at_random_states():
    kane, th, om, params, tau, outputs = _pendulum_kane()
    model = MechanicsModel.from_kane(kane, [th], [om], params, [tau], outputs=outputs)
    assert model.state_names == ("theta", "omega") and model.n_q == 1
    rng = np.random.default_rng(20240901)
    for _ in range(20):
        p = np.array([rng.uniform(0.1, 5), rng.uniform(0.1, 2), rng.uniform(1, 20)])
        x, u = rng.uniform(-4, 4, 2), rng.uniform(-3, 3)
        np.testing.assert_allclose(model.rhs(0.0, x, [u], p), _pendulum_closed_form(x, u, p),
                                   rtol=RTOL, atol=1e-12)
        out = model.outputs(0.0, x, [u], p)
        np.testing.assert_allclose([out["bob_x"], out["bob_y"]],
                                   [p[1] * np.sin(x[0]), -p[1] * np.cos(x[0])], rtol=RTOL)
    assert model.dependent_speeds(x, [u], p).shape == (0,)


def test_lagrange_pendulum_matches_closed_form_and_outputs_use_rates():
    th = me.dynamicsymbols("theta")
    tau = me.dynamicsymbols("tau")
    m, l, g = sp.symbols("m l g", positive=True)
    lagrangian = m * l**2 * th.diff() ** 2 / 2 + m * g * l * sp.cos(th)
    n_frame = me.ReferenceFrame("N")
    arm = n_frame.orientnew("A", "Axis", (th, n_frame.z))
    lm = me.LagrangesMethod(lagrangian, [th], forcelist=[(arm, tau * n_frame.z)],
                            frame=n_frame)
    lm.form_lagranges_equations()
    energy = lagrangian - 2 * m * g * l * sp.cos(th)      # T + V with V = -m g l cos(theta)
    model = MechanicsModel.from_lagrange(lm, [th], (m, l, g), [tau],
                                         outputs={"energy": energy})
    assert model.state_names == ("theta", "dtheta/dt")
    rng = np.random.default_rng(7)
    for _ in range(20):
        p = np.array([rng.uniform(0.1, 5), rng.uniform(0.1, 2), rng.uniform(1, 20)])
        x, u = rng.uniform(-4, 4, 2), rng.uniform(-3, 3)
        np.testing.assert_allclose(model.rhs(0.0, x, [u], p), _pendulum_closed_form(x, u, p),
                                   rtol=RTOL, atol=1e-12)
        e = model.outputs(0.0, x, [u], p)["energy"]
        assert e == pytest.approx(p[0] * p[1] ** 2 * x[1] ** 2 / 2 - p[0] * p[2] * p[1]
                                  * np.cos(x[0]), rel=RTOL, abs=1e-12)


def test_lagrange_with_holonomic_constraint_drops_multipliers():
    """Cartesian pendulum x^2 + y^2 = l^2: theta = atan2(x, -y), theta'' = -(g/l) sin(theta)."""
    x, y = me.dynamicsymbols("x y")
    m, l, g = sp.symbols("m l g", positive=True)
    lagrangian = m * (x.diff() ** 2 + y.diff() ** 2) / 2 - m * g * y
    lm = me.LagrangesMethod(lagrangian, [x, y], hol_coneqs=[x**2 + y**2 - l**2])
    lm.form_lagranges_equations()
    model = MechanicsModel.from_lagrange(lm, [x, y], (m, l, g))
    rng = np.random.default_rng(11)
    for _ in range(10):
        p = np.array([rng.uniform(0.1, 5), rng.uniform(0.1, 2), 9.81])
        th, om = rng.uniform(-2.5, 2.5), rng.uniform(-3, 3)
        st = np.array([p[1] * np.sin(th), -p[1] * np.cos(th),
                       p[1] * np.cos(th) * om, p[1] * np.sin(th) * om])
        dx = model.rhs(0.0, st, [], p)
        th_dd = -p[2] / p[1] * np.sin(th)
        expected = [p[1] * (np.cos(th) * th_dd - np.sin(th) * om**2),
                    p[1] * (np.sin(th) * th_dd + np.cos(th) * om**2)]
        np.testing.assert_allclose(dx[:2], st[2:], rtol=RTOL)
        np.testing.assert_allclose(dx[2:], expected, rtol=1e-9, atol=1e-10)


def test_nonholonomic_ball_on_incline_at_random_states():
    kane, q, u, dep, params, force = _incline_kane()
    model = MechanicsModel.from_kane(kane, q, u, params, [force])
    assert model.dependent_names == ("omega_x", "omega_y")
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = _random_ball_params(rng)
        m, r, i_c, g, alpha = p
        k = i_c / (m * r**2)
        x, f = rng.uniform(-2, 2, 5), rng.uniform(-3, 3)
        dx = model.rhs(0.0, x, [f], p)
        a = (g * np.sin(alpha) + f / m) / (1 + k)
        np.testing.assert_allclose(dx, [x[2], x[3], a, 0.0, 0.0], rtol=RTOL, atol=1e-12)
        np.testing.assert_allclose(model.dependent_speeds(x, [f], p), [-x[3] / r, x[2] / r],
                                   rtol=RTOL)


def test_time_dependent_constraint_needs_time():
    """Belt accelerating at c: a = (g sin(alpha) + F/m + k c) / (1 + k), omega_y = (v_x - c t)/r."""
    kane, q, u, _, params, force = _incline_kane(belt=True)
    model = MechanicsModel.from_kane(kane, q, u, params, [force])
    rng = np.random.default_rng(13)
    for _ in range(10):
        p = np.r_[_random_ball_params(rng), rng.uniform(0.1, 3.0)]
        m, r, i_c, g, alpha, c = p
        k = i_c / (m * r**2)
        x, f, t = rng.uniform(-2, 2, 5), rng.uniform(-3, 3), rng.uniform(0, 5)
        a = (g * np.sin(alpha) + f / m + k * c) / (1 + k)
        np.testing.assert_allclose(model.rhs(t, x, [f], p)[2], a, rtol=RTOL)
        np.testing.assert_allclose(model.dependent_speeds(x, [f], p, t=t),
                                   [-x[3] / r, (x[2] - c * t) / r], rtol=RTOL, atol=1e-12)
    with pytest.raises(ValueError, match="depend on time"):
        model.dependent_speeds(x, [f], p)


def test_state_order_is_the_callers_and_integration_matches_closed_form():
    kane, (x, y), (vx, vy, wz), _, params, force = _incline_kane()
    model = MechanicsModel.from_kane(kane, [y, x], [wz, vx, vy], params, [force])
    assert model.state_names == ("y", "x", "omega_z", "v_x", "v_y")
    p = np.array([1.3, 0.2, 0.4 * 1.3 * 0.04, 9.81, 0.3])
    x0 = np.array([0.1, -0.2, 5.0, 0.3, -0.4])
    sol = solve_ivp(model.rhs, (0, 1.0), x0, method="DOP853", rtol=1e-12, atol=1e-12,
                    args=([0.0], p))
    a = p[3] * np.sin(p[4]) / 1.4
    expected = [0.1 - 0.4, -0.2 + 0.3 + a / 2, 5.0, 0.3 + a, -0.4]
    np.testing.assert_allclose(sol.y[:, -1], expected, rtol=1e-10, atol=1e-12)


def test_undeclared_symbols_and_bad_orders_are_refused():
    kane, q, u, _, (m, r, i_c, g, alpha), force = _incline_kane()
    with pytest.raises(ValueError, match="not declared.*g"):
        MechanicsModel.from_kane(kane, q, u, (m, r, i_c, alpha), [force])
    with pytest.raises(ValueError, match="coordinates"):
        MechanicsModel.from_kane(kane, q[:1], u, (m, r, i_c, g, alpha), [force])
    with pytest.raises(ValueError, match="speeds"):
        MechanicsModel.from_kane(kane, q, (u[0], u[0]), (m, r, i_c, g, alpha), [force])
    model = MechanicsModel.from_kane(kane, q, u, (m, r, i_c, g, alpha), [force])
    with pytest.raises(ValueError, match="state has shape"):
        model.rhs(0.0, np.zeros(4), [0.0], np.ones(5))
    with pytest.raises(ValueError, match="missing"):
        model.params_vector({"m": 1.0})


def test_from_function_wraps_a_plain_rhs():
    def f(t, x, u, p):
        return np.array([x[1], -p[0] * x[0] + u[0] * np.cos(t)])

    model = MechanicsModel.from_function(f, state_names=("s", "ds"), param_names=("w2",),
                                         input_names=("a",), n_q=1,
                                         outputs={"energy": lambda t, x, u, p: x[1] ** 2 / 2})
    np.testing.assert_allclose(model.rhs(0.5, [1.0, 2.0], [3.0], [4.0]),
                               [2.0, -4.0 + 3.0 * np.cos(0.5)])
    traj = model.output_trajectory([0, 1], [[1, 2], [0, 1]], [[0], [0]], [4.0])
    np.testing.assert_allclose(traj["energy"], [2.0, 0.5])


def _turntable():
    path = ROOT / "examples" / "turntable" / "turntable_model.py"
    spec = importlib.util.spec_from_file_location("turntable_model", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module          # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module.derive()


def test_turntable_example_obeys_the_closed_form():
    d = _turntable()
    with pytest.raises(ValueError, match="input rates"):
        MechanicsModel.from_kane(d.kane, d.q, d.u, d.params, d.inputs)
    held = MechanicsModel.from_kane(d.kane, d.q, d.u, d.params, d.inputs, outputs=d.outputs,
                                    input_rates="held")
    rated = MechanicsModel.from_kane(d.kane, d.q, d.u, d.params, d.inputs, input_rates="supplied")
    assert rated.input_names == ("Omega", "dOmega/dt")
    rng = np.random.default_rng(5)
    for _ in range(20):
        m, r = rng.uniform(0.1, 5), rng.uniform(0.01, 0.3)
        p = np.array([m, r, rng.uniform(0.1, 1.0) * m * r**2])
        k = p[2] / (m * r**2)
        quat = rng.normal(size=4)
        x = np.r_[rng.uniform(-1, 1, 2), quat / np.linalg.norm(quat), rng.uniform(-1, 1, 3)]
        om, om_dot = rng.uniform(-5, 5), rng.uniform(-5, 5)
        pos, vel = x[:2], x[6:8]
        zx = np.array([[0.0, -1.0], [1.0, 0.0]])
        a_held = om * k / (1 + k) * zx @ vel
        np.testing.assert_allclose(held.rhs(0.0, x, [om], p)[6:8], a_held, rtol=RTOL, atol=1e-12)
        a_rated = k / (1 + k) * (om * zx @ vel + om_dot * zx @ pos)
        np.testing.assert_allclose(rated.rhs(0.0, x, [om, om_dot], p)[6:8], a_rated,
                                   rtol=RTOL, atol=1e-12)
        w = held.dependent_speeds(x, [om], p)
        np.testing.assert_allclose(w, [(om * pos[0] - vel[1]) / r, (vel[0] + om * pos[1]) / r],
                                   rtol=RTOL, atol=1e-12)
        q0, qv = x[2], x[3:6]
        omega = np.r_[w, x[8]]                       # world components
        quat_rate = 0.5 * np.r_[-omega @ qv, q0 * omega + np.cross(omega, qv)]
        np.testing.assert_allclose(held.rhs(0.0, x, [om], p)[2:6], quat_rate, rtol=RTOL,
                                   atol=1e-12)
        out = held.outputs(0.0, x, [om], p)
        assert abs(out["slip_x"]) < 1e-12 and abs(out["slip_y"]) < 1e-12
        assert out["quat_norm"] == pytest.approx(1.0, rel=1e-14)


def test_a_cached_model_is_served_without_sympy_and_rebuilt_when_its_source_changes(tmp_path):
    """MechanicsModel.cached: the first start derives (and stores generated code), the next
    one in a fresh interpreter neither derives nor imports sympy and computes the same; an
    edit of the source derives again."""
    import subprocess
    import sys
    src = tmp_path / "pendulum_model.py"
    src.write_text(
        "import sympy as sp\nfrom sympy.physics import mechanics as me\n"
        "from analytic.mechanics import MechanicsModel\n"
        "def build():\n"
        "    q, u = me.dynamicsymbols('q u')\n"
        "    m, l, g = sp.symbols('m l g', positive=True)\n"
        "    N = me.ReferenceFrame('N'); B = N.orientnew('B', 'Axis', (q, N.z))\n"
        "    O = me.Point('O'); O.set_vel(N, 0); B.set_ang_vel(N, u * N.z)\n"
        "    P = O.locatenew('P', l * B.x); P.v2pt_theory(O, N, B)\n"
        "    kane = me.KanesMethod(N, [q], [u], kd_eqs=[q.diff() - u])\n"
        "    kane.kanes_equations([me.Particle('p', P, m)], [(P, -m * g * N.y)])\n"
        "    return MechanicsModel.from_kane(kane, [q], [u], [m, l, g])\n")
    script = ("import sys, json\nsys.path.insert(0, {d!r})\n"
              "from analytic.mechanics import MechanicsModel\n"
              "built = []\n"
              "def build():\n    import pendulum_model\n    built.append(1)\n    return pendulum_model.build()\n"
              "m = MechanicsModel.cached(build, sources=[{s!r}], name='pendulum')\n"
              "print(json.dumps([bool(built), 'sympy' in sys.modules, "
              "list(m.rhs(0.0, [0.3, 0.1], [], [1.0, 0.5, 9.81]))]))\n").format(d=str(tmp_path), s=str(src))
    env = {**__import__("os").environ, "CROSSVAL_CACHE_DIR": str(tmp_path / "cache")}

    def start():
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)
    import json
    cold, warm = start(), start()
    assert cold[0] and cold[1]                       # derived, with sympy
    assert not warm[0] and not warm[1]               # served, sympy never imported
    assert warm[2] == cold[2]                        # the same numbers
    src.write_text(src.read_text().replace("-m * g * N.y", "-2 * m * g * N.y"))
    edited = start()
    assert edited[0] and edited[2] != cold[2]        # a changed derivation is derived again
