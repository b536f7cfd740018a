"""Fixed-step RK4 under the project's zero-order-hold protocol, and the result object.

The input is held constant over each control period (open-loop signals sampled
at the period's midpoint, feedback laws evaluated at its start from the model's
own state); the period is split into ``substeps`` RK4 steps, so every period
boundary is a step boundary and the integration "restarts" there with the new
held value. RK4's local error is O(h^5); ``tests/test_butterfly.py`` shows the
h-halving difference is < 1e-10 m at the default step.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    """Result of one simulation: sample times (s), states, held inputs and outputs."""
    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    outputs: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)


def rk4_zoh(rhs, x0, t_end, period, substeps, signal=None, feedback=None, stop=None):
    """Integrate x' = rhs(t, x, u) with u held per period.

    Parameters
    ----------
    rhs : callable f(t, x, u)
    x0 : array
    t_end, period : float, s
    substeps : int, RK4 steps per period
    signal : callable u(t) for open-loop input (sampled at the period midpoint)
    feedback : callable u(t, x) evaluated at the period start
    stop : optional callable stop(t, x) -> bool checked at period ends

    Returns ``(times, states, inputs)`` sampled at period boundaries; ``inputs[k]``
    is the value held over the period that *starts* at ``times[k]`` (last entry
    repeats the previous).
    """
    n_per = int(round(t_end / period))
    h = period / substeps
    x = np.array(x0, float)
    ts = [0.0]
    xs = [x.copy()]
    us = []
    for k in range(n_per):
        t0 = k * period
        if feedback is not None:
            u = float(feedback(t0, x))
        elif signal is not None:
            u = float(signal(t0 + 0.5 * period))
        else:
            u = 0.0
        us.append(u)
        for j in range(substeps):
            t = t0 + j * h
            k1 = rhs(t, x, u)
            k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1, u)
            k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2, u)
            k4 = rhs(t + h, x + h * k3, u)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        ts.append((k + 1) * period)
        xs.append(x.copy())
        if stop is not None and stop(ts[-1], x):
            break
    us.append(us[-1] if us else 0.0)
    return np.array(ts), np.array(xs), np.array(us)
