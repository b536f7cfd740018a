"""Compiled right-hand sides of the six formulations and a compiled held-input simulation.

Same equations as :mod:`.numeric` (``q'' = A^-1 (Q - B v - C q1'q2' - D q' - G)``,
the 2x2 solve by Cramer's rule, ``Q = (k1, k2) tau``), printed by
:mod:`analytic.held.codegen` as numba code:

    rhs(t, x, u, p, out)    x = [q1, q2, q1', q2'],  u = [tau] [N m],
                            p = [k1, k2, M1, M2, R, e, J1, J2, c1, c2, g]

``(k1, k2)`` is the torque map (:meth:`.numeric.NumericModel.torque_map`), so
one rhs serves a formulation with and without the excess reaction torque.

The generated source is cached on disk under a key made of the source text of
every module of this package (the derivation's inputs) and of the generator,
so a warm start skips the sympy derivation as well as numba's compilation, and
any edit of the derivation (or of anything else in this package) rebuilds.

:func:`simulate_compiled` computes the arrays that
:func:`.simulate.simulate` computes (states at the hold instants and the held
torque), with the integrator restarted at every sample instant as there.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from analytic.held import PeriodIntegrator, integrate_held
from analytic.held.codegen import load_rhs, load_rhs_python, package_key_source
from analytic.held.store import cached

from .simulate import observation

#: p of the generated rhs: the torque map, then the derivation's parameters
#: (:data:`.derivation.PARAM_SYMBOLS` by name; :func:`_build` checks the two agree)
PARAM_LAYOUT = ("k1", "k2", "M1", "M2", "R", "e", "J1", "J2", "c1", "c2", "g")
_PACKAGE = Path(__file__).resolve().parent


def _key_source(name: str) -> str:
    """Everything the generated rhs of formulation ``name`` depends on."""
    return package_key_source(f"shell_pendulum formulation {name}", _PACKAGE)


def _build(name: str) -> str:
    # a cache miss only: the symbolic derivation and the printer (sympy) are imported here
    from analytic.held.codegen import rhs_source

    from .derivation import PARAM_SYMBOLS, dq, q
    from .numeric import _acceleration_exprs, input_symbols
    if PARAM_LAYOUT[2:] != tuple(s.name for s in PARAM_SYMBOLS):
        raise RuntimeError(f"PARAM_LAYOUT {PARAM_LAYOUT[2:]} is not the derivation's "
                             f"{tuple(s.name for s in PARAM_SYMBOLS)}")
    _Q1, _Q2, _, _tau, _k1, _k2 = input_symbols()
    acc = _acceleration_exprs(name)
    Q = {_Q1: _k1 * _tau, _Q2: _k2 * _tau}
    exprs = [dq[0], dq[1], acc[0].subs(Q), acc[1].subs(Q)]
    doc = (f"Shell pendulum, formulation {name}: x = [q1, q2, q1', q2'], u = [tau], "
           f"p = {list(PARAM_LAYOUT)}.")
    return rhs_source(exprs, [q[0], q[1], dq[0], dq[1]], [_tau], [_k1, _k2, *PARAM_SYMBOLS],
                      doc=doc)


def _entry(name: str):
    from .formulations import FORMULATIONS
    if name not in FORMULATIONS:
        raise ValueError(f"unknown formulation {name!r}; choose one of {sorted(FORMULATIONS)}")
    return cached(_key_source(name), lambda: _build(name), tag=f"shell_pendulum_{name}")


@cache
def compiled_rhs(name: str):
    """Numba ``rhs(t, x, u, p, out)`` of formulation ``name`` ("A" ... "F"), from the cache."""
    return load_rhs(_entry(name))


@cache
def python_rhs(name: str):
    """The same generated ``rhs`` as plain Python, without numba (:func:`load_rhs_python`): the
    equation check runs its straight-line body on arrays of states."""
    return load_rhs_python(_entry(name))


def parameter_vector(model) -> np.ndarray:
    """``p`` of :data:`PARAM_LAYOUT` for a :class:`.numeric.NumericModel`."""
    k1, k2 = (float(v) for v in model.torque_map())
    return np.array([k1, k2, *model.params.as_tuple()], dtype=float)


@dataclass(frozen=True)
class CompiledRun:
    """Result of :func:`simulate_compiled`.

    Attributes
    ----------
    states : ndarray (n + 1, 4)
        ``[q1, q2, q1', q2']`` [rad, rad/s] at ``t_k = k T``.
    torque : ndarray (n,)
        Held motor torque of each period [N m].
    wall_s : float
        Wall time of the integration loop [s].
    counts : dict
        Right-hand-side evaluations, accepted and rejected steps.
    """

    states: np.ndarray
    torque: np.ndarray
    wall_s: float
    counts: dict


def _torque(value) -> float:
    """The one channel (motor torque [N m]) of a law's value (a float or a 1-element array)."""
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.size != 1:
        raise ValueError(f"the shell pendulum has one input channel; the law gave {v.size} values")
    return float(v[0])


def _torques(values: list) -> np.ndarray:
    """The held torques [N m] of an open-loop law's values (one channel each)."""
    v = np.asarray(values, dtype=float)
    if v.ndim > 1 and v.shape[1:] != (1,):
        raise ValueError(f"the shell pendulum has one input channel; the law gave {v.shape[1:]}")
    return v.reshape(len(values))


def _open_loop_values(law, n: int, period: float):
    """An open-loop law's values of periods ``0 .. n-1`` (its ``samples(n)`` when it has one)."""
    fast = getattr(law, "samples", None)
    return fast(n) if fast is not None else [law(k, k * period, {}) for k in range(n)]


def _settings(settings, period: float) -> tuple[str, dict]:
    """(method, keyword settings) from an ``IntegratorSettings``-like object."""
    method = settings.method
    if method not in ("dop853", "dopri5"):
        raise ValueError(f"settings {settings.name!r}: method {method!r} has no compiled "
                         "counterpart (dop853, dopri5)")
    return method, dict(rtol=settings.rtol, atol=settings.atol, first_step=settings.first_step,
                        max_step=settings.max_step)


def simulate_compiled(model, law, t_final: float, settings, theta0=(0.0, 0.0),
                      dtheta0=(0.0, 0.0), x0: float = 0.0,
                      period: float | None = None) -> CompiledRun:
    """The held-input run of :func:`.simulate.simulate`, integrated in compiled code.

    Parameters
    ----------
    model : NumericModel
        Formulation, excess flag and parameters.
    law : InputLaw or array (n,)
        A law (``period``, ``feedback``, ``reset()``, ``law(k, t, obs)``), or
        the held torques [N m] themselves (then ``period`` is required).
    t_final : float
        End time [s]; ``n = round(t_final / T)`` periods.
    settings : IntegratorSettings
        ``method`` ("dop853" or "dopri5"), ``rtol``, ``atol``, ``max_step``
        [s], ``first_step`` [s] with the meaning of ``simulate``.
    theta0, dtheta0 : pair of float
        Initial absolute angles [rad] and rates [rad/s] ``(theta_b, theta_p)``.
    x0 : float
        Initial ball position [m] (observations of feedback laws only).
    """
    form, p = model.formulation, model.params
    rhs = compiled_rhs(form.name)
    params = parameter_vector(model)
    qq, dqq = form.coordinates(np.asarray(theta0, float), np.asarray(dtheta0, float))
    y0 = np.concatenate([qq, dqq])
    if isinstance(law, np.ndarray):
        if period is None:
            raise ValueError("held torques given as an array: pass period [s]")
        torque = np.ascontiguousarray(law, dtype=float)
        n = int(round(t_final / period))
        if torque.shape != (n,):
            raise ValueError(f"{n} periods need {n} held torques, got shape {torque.shape}")
        law = None
    else:
        period = law.period
        n = int(round(t_final / period))
    method, kw = _settings(settings, period)
    counts: dict = {}
    start = time.perf_counter()
    if law is not None and law.feedback:
        states, torque, counts = _feedback_loop(rhs, params, law, n, y0, form.S, x0,
                                                p.shell_radius, method, kw)
    else:
        if law is not None:
            law.reset()
            torque = _torques(_open_loop_values(law, n, period))
        states = integrate_held(rhs, y0, torque[:, None], params, period, method, counts=counts,
                                **kw)
    return CompiledRun(states, torque, time.perf_counter() - start, counts)


def _feedback_loop(rhs, params, law, n, y0, S, x0, radius, method, kw):
    """Python loop over periods: the law on the sampled state, one compiled period each."""
    stepper = PeriodIntegrator(rhs, params, law.period, method, **kw)
    states = np.empty((n + 1, 4))
    states[0] = y = y0
    torque = np.empty(n)
    u = np.empty(1)
    law.reset()
    for k in range(n):
        obs = observation(S @ y[:2], S @ y[2:], x0, radius)
        u[0] = torque[k] = _torque(law(k, k * law.period, obs))
        y = stepper.step(y, u, k)
        states[k + 1] = y
    c = stepper.counts
    return states, torque, {"nfev": int(c[0]), "naccept": int(c[1]), "nreject": int(c[2])}
