"""Compiled right-hand sides of the Sphericle and their held-input integration.

The equations of :mod:`.dynamics` (route A of :mod:`.derivation`) and of
:mod:`.kinematics` (eq. 3), printed by :mod:`analytic.held.codegen` as numba
code with the convention ``rhs(t, x, u, p, out)``:

``dynamic_rhs()``
    x = the 14-state of :mod:`.dynamics`, u = [u_f (N), u_tau (N m)],
    p = :data:`PARAM_LAYOUT` (:func:`parameter_vector`). R_u is formed from the
    normalized cart quaternion (as :func:`.rotations.quat_to_mat` does), and
    ``Mbar dnu/dt = Fbar u - n1 - n2`` is solved in the generated code by
    LDL^T (Mbar is symmetric positive definite, the mass matrix of a
    conservative system: no pivoting is needed; the numpy route uses LAPACK's
    LU with pivoting, the two agree to rounding).
``dynamic_rhs(printed_n=True)``
    the same with the print's N_i(j,j) = 0 (no nu_j^2 terms; the erratum's demonstration).
``kinematic_rhs("global")``, ``kinematic_rhs("chart")``
    eq. 3 in global form, x = [x, y, theta, q_s], and in the (u, v, psi) chart,
    x = [x, y, u, v, psi, theta]; u = [u1 (m/s), u2 (rad/s)], p = [rho].

The generated text is cached on disk (:mod:`.cache`: the key covers every module
of this package and the generator), so a warm start neither derives nor compiles.

Integration (:func:`held_run`): an input array runs every period in one compiled
call (:func:`analytic.held.integrate_held`), a law ``law(k, t_k, x_k)`` period by
period (:class:`analytic.held.PeriodIntegrator`); the integrator restarts at
every hold instant in both. The quaternions are not renormalized between periods
(the compiled loop has no boundary hook; the right-hand sides are homogeneous of
degree one in each quaternion, so its norm only scales it): the returned states
are normalized. The scipy backend of :mod:`.dynamics` renormalizes at every
boundary instead; the two agree to the integrator's tolerance (tests).
"""
from __future__ import annotations

import time
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from .cache import cached_rhs
from .params import PARAM_NAMES, Params

if TYPE_CHECKING:
    import sympy as sp

# sympy and the derivation are imported by the functions that build expressions, which
# run on a cache miss only: a warm start loads the generated code without them.

#: p of the dynamic rhs: the derivation's parameters, then the input map (Fbar rows 3, 4)
PARAM_LAYOUT = PARAM_NAMES + ("F31", "F32", "F41", "F42")


@cache
def _state_symbols() -> tuple[tuple, tuple]:
    """(state symbols X (14), input symbols U (2)) of the dynamic rhs (sympy)."""
    import sympy as sp
    return sp.symbols("x y qs0:4 qu0:4 nu0:4", real=True), sp.symbols("u_f u_tau", real=True)


def parameter_vector(params: Params) -> np.ndarray:
    """``p`` of :data:`PARAM_LAYOUT` [SI units] for the dynamic rhs."""
    v = params.symbol_values()
    return np.array([v[k] for k in PARAM_NAMES] + list(np.asarray(params.input_map, float).ravel()))


def quat_matrix(q) -> sp.Matrix:
    """Rotation matrix of the normalized quaternion ``q = (w, x, y, z)`` (sympy)."""
    import sympy as sp
    w, a, b, c = q
    k = 1 / (w ** 2 + a ** 2 + b ** 2 + c ** 2)
    return sp.Matrix([[1 - 2 * k * (b * b + c * c), 2 * k * (a * b - w * c), 2 * k * (a * c + w * b)],
                      [2 * k * (a * b + w * c), 1 - 2 * k * (a * a + c * c), 2 * k * (b * c - w * a)],
                      [2 * k * (a * c - w * b), 2 * k * (b * c + w * a), 1 - 2 * k * (a * a + b * b)]])


def quat_rate(q, w) -> list:
    """dq/dt = 1/2 [0, w] (x) q for a world angular velocity ``w`` (sympy)."""
    import sympy as sp
    qw, qx, qy, qz = q
    half = sp.Rational(1, 2)
    return [half * (-w[0] * qx - w[1] * qy - w[2] * qz), half * (w[0] * qw + w[1] * qz - w[2] * qy),
            half * (-w[0] * qz + w[1] * qw + w[2] * qx), half * (w[0] * qy - w[1] * qx + w[2] * qw)]


def ldl_solve(m: sp.Matrix, b: sp.Matrix) -> list:
    """x with m x = b, m symmetric positive definite, by LDL^T without pivoting (sympy).

    The entries are built as expression trees sharing their subexpressions; the
    printer's common-subexpression elimination turns them into straight-line code.
    """
    n = m.rows
    low, d = {}, {}
    for j in range(n):
        d[j] = m[j, j] - sum(low[j, k] ** 2 * d[k] for k in range(j))
        for i in range(j + 1, n):
            low[i, j] = (m[i, j] - sum(low[i, k] * low[j, k] * d[k] for k in range(j))) / d[j]
    z = {}
    for i in range(n):
        z[i] = b[i] - sum(low[i, k] * z[k] for k in range(i))
    x = {}
    for i in reversed(range(n)):
        x[i] = z[i] / d[i] - sum(low[k, i] * x[k] for k in range(i + 1, n))
    return [x[i] for i in range(n)]


def dynamic_exprs(printed_n: bool = False) -> tuple[list, list]:
    """(dX/dt expressions, parameter symbols in :data:`PARAM_LAYOUT` order) of the dynamic model."""
    import sympy as sp

    from .derivation import drop_squared_terms, kane_symbolic
    _X, _U = _state_symbols()
    s = kane_symbolic()
    p = list(s["params"]) + list(sp.symbols(" ".join(PARAM_LAYOUT[len(PARAM_NAMES):]), real=True))
    r = quat_matrix(_X[6:10])
    nu = _X[10:14]
    rep = {**dict(zip(list(s["R"]), list(r))), **dict(zip(list(s["nu"]), nu))}
    n1 = drop_squared_terms(s["n1"], list(s["nu"])) if printed_n else s["n1"]
    fbar = sp.Matrix([[0, 0], [0, 0], [p[9], p[10]], [p[11], p[12]]])
    rhs_b = (fbar * sp.Matrix(_U) - n1 - s["n2"]).xreplace(rep)
    nud = ldl_solve(s["Mbar"].xreplace(rep), rhs_b)
    w_s = [nu[0], nu[1], 0]
    w_u = [w_s[i] + nu[2] * r[i, 1] + nu[3] * r[i, 2] for i in range(3)]
    rho = p[0]
    return [rho * nu[1], -rho * nu[0], *quat_rate(_X[2:6], w_s), *quat_rate(_X[6:10], w_u), *nud], p


@cache
def dynamic_rhs(printed_n: bool = False, python: bool = False):
    """Numba ``rhs(t, x, u, p, out)`` of the dynamic model (from the disk cache); ``python=True``:
    the same generated text as plain Python, without numba (the equation check runs it on
    arrays of states, :mod:`analytic.held.rows`)."""
    name = "dynamic_printed_n" if printed_n else "dynamic"

    def build() -> str:
        from analytic.held.codegen import rhs_source
        exprs, p = dynamic_exprs(printed_n)
        _X, _U = _state_symbols()
        doc = (f"Sphericle dynamic model{' with the print N_i(j,j) = 0' if printed_n else ''}: "
               f"x = [x, y, q_s, q_u, nu], u = [u_f, u_tau], p = {list(PARAM_LAYOUT)}.")
        return rhs_source(exprs, _X, _U, p, doc=doc)
    return cached_rhs(name, build, python)


def kinematic_exprs(route: str) -> tuple[list, list, list]:
    """(expressions, states, inputs) of eq. 3, ``route`` "global" or "chart"; p = [rho]."""
    import sympy as sp
    rho = sp.Symbol("rho", positive=True)
    u1, u2 = u = sp.symbols("u1 u2", real=True)
    if route == "global":
        x = sp.symbols("x y theta qs0:4", real=True)
        th = x[2]
        w = [-u1 / rho * sp.sin(th), u1 / rho * sp.cos(th), 0]
        return [sp.cos(th) * u1, sp.sin(th) * u1, u2, *quat_rate(x[3:7], w)], list(x), list(u)
    if route == "chart":
        x = sp.symbols("x y u v psi theta", real=True)
        _, _, _, v, psi, th = x
        c = sp.cos(th + psi)
        g1 = [sp.cos(th), sp.sin(th), c / (rho * sp.cos(v)), -sp.sin(th + psi) / rho, sp.tan(v) * c / rho, 0]
        return [g * u1 for g in g1[:5]] + [u2], list(x), list(u)
    raise ValueError(f"route must be 'global' or 'chart', got {route!r}")


@cache
def kinematic_rhs(route: str):
    """Numba ``rhs(t, x, u, p, out)`` of eq. 3 in ``route`` form, p = [rho] (from the disk cache)."""
    def build() -> str:
        import sympy as sp

        from analytic.held.codegen import rhs_source
        exprs, x, u = kinematic_exprs(route)
        return rhs_source(exprs, x, u, [sp.Symbol("rho", positive=True)],
                          doc=f"Sphericle kinematic model (eq. 3), {route} form; p = [rho].")
    if route not in ("global", "chart"):
        raise ValueError(f"route must be 'global' or 'chart', got {route!r}")
    return cached_rhs(f"kinematic_{route}", build)


def stepper_settings(stepper) -> tuple[str, dict]:
    """(method, keyword settings of :func:`analytic.held.method_config`) of an
    :class:`analytic.zoh.Adaptive` or :class:`analytic.zoh.FixedRK4` stepper."""
    from analytic.zoh import Adaptive, FixedRK4
    if isinstance(stepper, Adaptive):
        return stepper.method, dict(rtol=stepper.rtol, atol=stepper.atol, first_step=stepper.first_step,
                                    max_step=stepper.max_step)
    if isinstance(stepper, FixedRK4):
        return "rk4", dict(substeps=stepper.substeps)
    raise TypeError(f"no compiled counterpart of stepper {stepper!r}")


def held_run(rhs, p, x0, inputs, period: float, n: int, stepper, quats: tuple[slice, ...] = ()):
    """Integrate a compiled ``rhs`` over ``n`` hold periods of ``period`` [s].

    Parameters
    ----------
    rhs : numba dispatcher
        ``rhs(t, x, u, p, out)``.
    p : ndarray
        Its parameter vector.
    x0 : array_like
        State at t = 0.
    inputs : ndarray (>= n, nu) or callable
        Held inputs per period, or a law ``law(k, t_k, x_k) -> u`` evaluated at each period's start.
    stepper : analytic.zoh.Adaptive or FixedRK4
        The settings (:func:`stepper_settings`).
    quats : tuple of slice
        State slices holding quaternions, normalized in the returned states.

    Returns
    -------
    states : ndarray (n + 1, nx)
        At ``t_k = k period``.
    inputs : ndarray (n, nu)
    meta : dict
        ``wall_s``, ``integrator``, ``nfev``, ``naccept``, ``nreject``, ``backend``.
    """
    from analytic.held import PeriodIntegrator, integrate_held
    method, kw = stepper_settings(stepper)
    x0 = np.ascontiguousarray(x0, dtype=float)
    start = time.perf_counter()
    if callable(inputs):
        integ = PeriodIntegrator(rhs, p, period, method, **kw)
        states = np.empty((n + 1, x0.size))
        states[0] = x = x0
        held = []
        for k in range(n):
            u = np.ascontiguousarray(inputs(k, k * period, x), dtype=float).reshape(-1)
            held.append(u)
            states[k + 1] = x = integ.step(x, u, k)
        held = np.array(held).reshape(n, -1)
        counts = dict(zip(("nfev", "naccept", "nreject"), (int(c) for c in integ.counts)))
    else:
        held = np.ascontiguousarray(np.asarray(inputs, float)[:n])
        counts = {}
        states = integrate_held(rhs, x0, held, p, period, method, counts=counts, **kw)
    for sl in quats:
        states[:, sl] /= np.linalg.norm(states[:, sl], axis=1, keepdims=True)
    meta = {"wall_s": time.perf_counter() - start, "backend": "compiled",
            "integrator": f"{stepper.describe()} (compiled, analytic.held)", **counts}
    return states, held, meta
