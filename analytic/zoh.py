"""Integration under a zero-order-hold input: the one held-input loop of the analytic side.

The input is held constant over each period ``[k Ts, (k+1) Ts)``; the
right-hand side is therefore discontinuous at every sample instant, and the
integrator is restarted there with the new held value.  Two steppers:

:class:`Adaptive`
    a Dormand–Prince code of scipy (``dop853``: DOP853, Hairer's 8(5,3) pair;
    ``dopri5``: the 5(4) pair of Matlab's ode45), restarted cheaply at every
    period boundary through :class:`scipy.integrate.ode`.
:class:`FixedRK4`
    classical RK4 with a fixed number of steps per period (every boundary is
    a step boundary).

The law is a callable ``law(k, t, x) -> u`` evaluated once per period at its
start (open-loop laws ignore ``x``; the caller samples them as it likes).
Pure numerics: numpy and scipy only (scipy is imported by the adaptive stepper when it
first runs, so that importing this module stays cheap).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np


class IntegrationError(RuntimeError):
    """The integrator failed (a step-size collapse, a non-finite state): names the time."""


@dataclass(frozen=True)
class Adaptive:
    """An adaptive Dormand–Prince stepper restarted at every period boundary.

    Parameters
    ----------
    name : str
        Label of the setting (``"tight"``, ``"ode45"``...).
    method : {"dop853", "dopri5"}
        scipy's Fortran codes behind :class:`scipy.integrate.ode`.
    rtol, atol : float
    max_step : float
        Largest step [s]; 0 for no limit.
    first_step : float
        First step at t = 0 [s]; 0 for the hold period.  Later restarts begin
        with ``min(period, max_step)``, the step a continuous run has reached there.
    """

    name: str
    method: str
    rtol: float
    atol: float
    max_step: float = 0.0
    first_step: float = 0.0

    def describe(self) -> str:
        extra = f", max_step={self.max_step:g} s" if self.max_step else ""
        first = f", first_step={self.first_step:g} s" if self.first_step else ""
        return f"{self.method} rtol={self.rtol:g} atol={self.atol:g}{extra}{first}"


@dataclass(frozen=True)
class FixedRK4:
    """Classical RK4 with ``substeps`` equal steps per hold period."""

    substeps: int
    name: str = "rk4"

    def describe(self) -> str:
        return f"RK4, {self.substeps} steps per period"


Law = Callable[[int, float, np.ndarray], np.ndarray]


def integrate_held(rhs: Callable, x0, period: float, n: int, law: Law, stepper,
                   args: tuple = (), after_period: Callable[[np.ndarray], np.ndarray] | None = None,
                   stop: Callable[[float, np.ndarray], bool] | None = None,
                   scalar_input: bool = False):
    """Integrate ``x' = rhs(t, x, u, *args)`` over ``n`` periods with ``u = law(k, t_k, x_k)`` held.

    Parameters
    ----------
    rhs : callable
        ``rhs(t, x, u, *args) -> dx``; ``u`` is the held input (a 1-D array).
    x0 : array_like
    period : float
        Hold period [s].
    n : int
        Number of periods.
    law : callable
        ``law(k, t_k, x_k) -> u``, evaluated once at the start of each period.
    stepper : Adaptive or FixedRK4
    after_period : callable, optional
        ``x -> x`` applied at each boundary (e.g. renormalising quaternions).
    stop : callable, optional
        ``stop(t, x) -> bool`` checked at each boundary; the run ends early when true.
    scalar_input : bool
        Pass a one-channel input to ``rhs`` as a float (spares a wrapper per evaluation).

    Returns
    -------
    states : ndarray, shape (m + 1, len(x0))
        At the boundaries ``t_k = k period`` (``m = n`` unless stopped).
    inputs : ndarray, shape (m, channels)
    meta : dict
        ``wall_s``, ``nfev`` (adaptive), the stepper's description.
    """
    x = np.array(x0, float)
    states = np.empty((n + 1, len(x)))
    states[0] = x
    inputs: list[np.ndarray] = []
    start = time.perf_counter()
    if isinstance(stepper, FixedRK4):
        step = _rk4_period(rhs, period, stepper.substeps, args)
    else:
        step = _adaptive_period(rhs, period, stepper, args, restart=after_period is not None)
    m = n
    for k in range(n):
        t = k * period
        u = np.atleast_1d(np.asarray(law(k, t, x), float))
        inputs.append(u)
        x = step(k, t, x, float(u[0]) if scalar_input else u)
        if not np.all(np.isfinite(x)):
            raise IntegrationError(f"non-finite state at t = {t + period:.6g} s")
        if after_period is not None:
            x = after_period(x)
        states[k + 1] = x
        if stop is not None and stop(t + period, x):
            m = k + 1
            break
    meta = {"wall_s": time.perf_counter() - start, "integrator": stepper.describe(),
            "nfev": getattr(step, "nfev", lambda: 0)()}
    return states[:m + 1], np.array(inputs).reshape(m, -1), meta


def _rk4_period(rhs, period, substeps, args):
    h = period / substeps

    def step(k, t0, x, u):
        for j in range(substeps):
            t = t0 + j * h
            k1 = rhs(t, x, u, *args)
            k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1, u, *args)
            k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2, u, *args)
            k4 = rhs(t + h, x + h * k3, u, *args)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x
    return step


def _adaptive_period(rhs, period, s: Adaptive, args, restart: bool = False):
    from scipy.integrate import ode     # here, not at import: the compiled backend never needs it
    later = min(period, s.max_step) if s.max_step else period
    calls = [0]

    def f(t, x, u, *a):
        calls[0] += 1
        return rhs(t, x, u, *a)

    def make(first):
        return ode(f).set_integrator(s.method, rtol=s.rtol, atol=s.atol, max_step=s.max_step,
                                     first_step=first, nsteps=10**6)

    state = {"solver": make(s.first_step or later), "started": False}

    def step(k, t, x, u):
        solver = state["solver"]
        if k == 1 and s.first_step and s.first_step != later:
            solver = state["solver"] = make(later)
            state["started"] = False
        if not state["started"] or k == 0 or restart:   # restart: after_period changed x
            solver.set_initial_value(x, t)
            state["started"] = True
        # each integrate() is a fresh Dormand–Prince run from the current (t, x): the
        # integrator restarts at the sample instant with the new held value
        solver.set_f_params(u, *args)
        try:
            y = solver.integrate(t + period)
        except UserWarning as exc:      # scipy warns before failing; warnings-as-errors lands here
            raise IntegrationError(f"{s.method} failed at t = {t:.6g} s ({exc})") from None
        if not solver.successful():
            raise IntegrationError(f"{s.method} failed at t = {t:.6g} s "
                                   f"(status {solver.get_return_code()})")
        return y
    step.nfev = lambda: calls[0]
    return step
