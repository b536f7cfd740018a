"""Input signals and control laws shared by the analytic and MuJoCo sides.

One :class:`InputLaw` object feeds both sides.  The protocol is a zero-order
hold: the law is evaluated once per hold period ``Ts`` at the sample instants
``t_k = k Ts`` and its value is held over ``[t_k, t_k + Ts)``.

* MuJoCo holds ``ctrl`` constant over each of its steps anyway; the hold
  period is an integer number of MuJoCo steps, so MuJoCo sees exactly the
  held signal.
* The analytic integrator is restarted at every ``t_k`` with the same held
  value, so it integrates the very same piecewise-constant input.

Open-loop signals are sampled at the middle of each period (midpoint rule,
second-order accurate in Ts against the continuous signal); feedback laws are
evaluated on the state measured at ``t_k`` (causal, as a digital controller).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol


class Signal(Protocol):
    def __call__(self, t: float) -> float: ...


@dataclass(frozen=True)
class RaisedCosinePulse:
    """``u(t) = peak/2 (1 - cos(2 pi t / duration))`` for ``0 <= t <= duration``, else 0.

    The paper's "cosine function with a 5-s period and 1-Nm peak value".
    """

    peak: float = 1.0          # [N m]
    duration: float = 5.0      # [s]

    def __call__(self, t: float) -> float:
        if 0.0 <= t <= self.duration:
            return 0.5 * self.peak * (1.0 - math.cos(2.0 * math.pi * t / self.duration))
        return 0.0


class InputLaw(Protocol):
    """A control law evaluated once per hold period.

    ``feedback`` tells the simulators whether the law reads the observation
    (open-loop laws do not, which spares building it every period).
    """

    period: float
    feedback: bool

    def reset(self) -> None: ...

    def __call__(self, k: int, t: float, observation: dict[str, float]) -> float: ...


@dataclass
class OpenLoop:
    """Open-loop law: the signal sampled at the middle of each hold period."""

    signal: Signal
    period: float
    feedback = False

    def reset(self) -> None:
        pass

    def __call__(self, k: int, t: float, observation: dict[str, float]) -> float:
        return float(self.signal((k + 0.5) * self.period))


@dataclass
class DiscretePI:
    """Sampled PI law on one observable, ``u_k = sign (P e_k + I sum_j<=k e_j Ts)``.

    ``e_k = target - y(t_k)``; the integral is the rectangle sum up to and
    including sample k (backward Euler).  ``sign`` is part of the law: it is
    chosen so that the loop is stable (the plant's gain from motor torque to
    ball rate is negative, so ``sign = -1`` for the shell pendulum).
    """

    target: float
    kp: float
    ki: float
    period: float
    observable: str
    sign: float = -1.0
    feedback = True
    _integral: float = field(default=0.0, repr=False)

    def reset(self) -> None:
        self._integral = 0.0

    def __call__(self, k: int, t: float, observation: dict[str, float]) -> float:
        err = self.target - observation[self.observable]
        self._integral += err * self.period
        return self.sign * (self.kp * err + self.ki * self._integral)


def steps_per_period(period: float, timestep: float, path=None) -> int:
    """Integer number of simulator steps in a hold period; ModelError naming ``path`` if not."""
    n = round(period / timestep)
    if n < 1 or abs(n * timestep - period) > 1e-9 * period:
        from .errors import ModelError
        raise ModelError(path, f"the scenario's hold period {period} s is not a multiple of the "
                         f"MuJoCo timestep {timestep} s: choose a timestep that divides it")
    return int(n)
