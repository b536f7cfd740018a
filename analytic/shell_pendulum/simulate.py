"""Integrating the analytic formulations under a zero-order-hold input (scipy).

The held input makes the right-hand side discontinuous at every sample
instant, so the integrator is restarted there (see :mod:`crossval.signals`).
scipy's Fortran Dormand-Prince codes behind :class:`scipy.integrate.ode`
restart cheaply:

``ODE45``  the paper's Matlab settings: Dormand-Prince 5(4) (``dopri5``, the
           method of Matlab's ode45), RelTol 1e-6, AbsTol 1e-10, MaxStep 1e-3 s,
           InitialStep 1e-6 s at t = 0 (later restarts begin with min(period,
           MaxStep), the step a continuous run has reached there).
``TIGHT``  the reference: Dormand-Prince 8(5,3) (``dop853``), RelTol 1e-12,
           AbsTol 1e-14, first step = the hold period.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.integrate import ode

from crossval.errors import SimulationError
from crossval.signals import InputLaw
from crossval.trajectory import Trajectory

from .numeric import NumericModel, state_derivative_function


@dataclass(frozen=True)
class IntegratorSettings:
    name: str
    method: str                 # scipy.integrate.ode integrator name
    rtol: float
    atol: float
    max_step: float = 0.0       # 0: no limit
    first_step: float = 0.0     # 0: the hold period

    def describe(self) -> str:
        extra = f", max_step={self.max_step:g} s" if self.max_step else ""
        first = f", first_step={self.first_step:g} s" if self.first_step else ""
        return f"{self.method} rtol={self.rtol:g} atol={self.atol:g}{extra}{first}"


ODE45 = IntegratorSettings("ode45", "dopri5", 1e-6, 1e-10, 1e-3, 1e-6)
TIGHT = IntegratorSettings("tight", "dop853", 1e-12, 1e-14)
SETTINGS = {s.name: s for s in (ODE45, TIGHT)}

OBSERVABLES = ("ball_position", "ball_angle", "pendulum_angle", "motor_angle",
               "ball_rate", "pendulum_rate")


def observation(theta: np.ndarray, dtheta: np.ndarray, x0: float, radius: float) -> dict[str, float]:
    """Observables from absolute angles ``(theta_b, theta_p)`` and their rates."""
    return {"ball_position": x0 - radius * theta[0], "ball_angle": theta[0],
            "pendulum_angle": theta[1], "motor_angle": theta[1] - theta[0],
            "ball_rate": dtheta[0], "pendulum_rate": dtheta[1]}


def simulate(model: NumericModel, law: InputLaw, t_final: float,
             settings: IntegratorSettings = TIGHT, theta0=(0.0, 0.0), dtheta0=(0.0, 0.0),
             x0: float = 0.0) -> Trajectory:
    """Integrate ``model`` from rest (or the given absolute angles) under ``law``.

    Returns a :class:`~crossval.trajectory.Trajectory` sampled at the hold
    instants, with ``inputs["motor_torque"]`` the held torque of each period.
    """
    Ts = law.period
    n = int(round(t_final / Ts))
    form, p = model.formulation, model.params
    k1, k2 = (float(v) for v in model.torque_map())
    P = p.as_tuple()
    f = state_derivative_function(form.name)

    def make_solver(first_step):
        return ode(f).set_integrator(settings.method, rtol=settings.rtol, atol=settings.atol,
                                     max_step=settings.max_step, first_step=first_step,
                                     nsteps=10**6)

    # Matlab's InitialStep applies at t = 0; later restarts (at the sample instants) begin
    # with the step a continuous run has reached there, the period or MaxStep if smaller
    later = min(Ts, settings.max_step) if settings.max_step else Ts
    solver = make_solver(settings.first_step or later)
    q, dq = form.coordinates(np.asarray(theta0, float), np.asarray(dtheta0, float))
    y = np.concatenate([q, dq])
    S = form.S
    states = np.empty((n + 1, 4))
    states[0] = y
    solver.set_initial_value(y, 0.0)
    torque = np.empty(n)
    law.reset()
    start = time.perf_counter()
    obs: dict[str, float] = {}
    for k in range(n):
        t = k * Ts
        if law.feedback:
            obs = observation(S @ y[:2], S @ y[2:], x0, p.shell_radius)
        tau = float(law(k, t, obs))
        torque[k] = tau
        # each integrate() is a fresh Dormand-Prince run from the current (t, y):
        # the integrator restarts at the sample instant with the new held value
        if k == 1 and settings.first_step and settings.first_step != later:
            solver = make_solver(later).set_initial_value(y, t)
        solver.set_f_params(tau, k1, k2, *P)
        y = solver.integrate(t + Ts)
        if not solver.successful() or not np.all(np.isfinite(y)):
            raise SimulationError(None, f"{model.label}: integration failed at t={t:.6g} s "
                                  f"(scipy {settings.method} status {solver.get_return_code()})")
        states[k + 1] = y
    wall = time.perf_counter() - start
    theta = states[:, :2] @ S.T
    dtheta = states[:, 2:] @ S.T
    outputs = observation(theta.T, dtheta.T, x0, p.shell_radius)
    return Trajectory(model.label, np.arange(n + 1) * Ts, outputs, {"motor_torque": torque},
                      {"wall_s": wall, "integrator": settings.describe(), "formulation": form.name,
                       "excess": model.excess, "states": states})
