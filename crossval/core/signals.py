"""Held inputs: the one signal library both sides of every comparison use.

One :class:`InputLaw` object feeds both sides.  The protocol is a zero-order
hold: the law is evaluated once per hold period ``Ts`` at the sample instants
``t_k = k Ts`` and its value is held over ``[t_k, t_k + Ts)``.

* MuJoCo holds ``ctrl`` constant over each of its steps anyway; the hold
  period is an integer number of MuJoCo steps (:func:`steps_per_period`), so
  MuJoCo sees exactly the held signal.
* The analytic integrator is restarted at every ``t_k`` with the same held
  value, so it integrates the very same piecewise-constant input.

Open-loop signals are sampled at the middle of each period (:func:`midpoint`,
second-order accurate in Ts against the continuous signal); feedback laws are
evaluated on the state measured at ``t_k`` (causal, as a digital controller).
A law has one or more named channels (``names``); it returns one value per
channel, in that order.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field
from typing import Callable, Mapping, Protocol

import numpy as np


class Signal(Protocol):
    def __call__(self, t: float) -> float: ...


def midpoint(k: int, period: float) -> float:
    """The sample time of period ``k`` for an open-loop signal: ``(k + 1/2) Ts``."""
    return (k + 0.5) * period


def steps_per_period(period: float, timestep: float, path=None) -> int:
    """Integer number of simulator steps in a hold period; ModelError naming ``path`` if not."""
    from .errors import ModelError
    if not (math.isfinite(timestep) and timestep > 0):
        raise ModelError(path, f"option timestep = {timestep!r}: must be a positive, finite number")
    n = round(period / timestep)
    if n < 1 or abs(n * timestep - period) > 1e-9 * period:
        raise ModelError(path, f"the scenario's hold period {period} s is not a multiple of the "
                         f"MuJoCo timestep {timestep} s: choose a timestep that divides it")
    return int(n)


# -- signals of time --------------------------------------------------------------------
@dataclass(frozen=True)
class RaisedCosinePulse:
    """``u(t) = peak/2 (1 - cos(2 pi t / duration))`` for ``0 <= t <= duration``, else 0.

    Ylikorpi et al.'s "cosine function with a 5-s period and 1-Nm peak value".
    """

    peak: float
    duration: float          # s

    def __call__(self, t: float) -> float:
        if 0.0 <= t <= self.duration:
            return 0.5 * self.peak * (1.0 - math.cos(2.0 * math.pi * t / self.duration))
        return 0.0

    def rate(self, t: float) -> float:
        """du/dt [unit/s]."""
        if 0.0 <= t <= self.duration:
            w = 2.0 * math.pi / self.duration
            return 0.5 * self.peak * w * math.sin(w * t)
        return 0.0


@dataclass(frozen=True)
class SineSquaredPulse:
    """``u(t) = amplitude sin^2(pi (t - start) / width)`` on ``[start, start + width)``, else 0.

    Net impulse ``amplitude width / 2``; smooth at both ends.
    """

    amplitude: float
    width: float             # s
    start: float = 0.0       # s

    def __call__(self, t: float) -> float:
        s = (t - self.start) / self.width
        return self.amplitude * math.sin(math.pi * s) ** 2 if 0.0 <= s < 1.0 else 0.0

    def rate(self, t: float) -> float:
        """du/dt [unit/s]."""
        s = (t - self.start) / self.width
        return (self.amplitude * math.pi / self.width * math.sin(2.0 * math.pi * s)
                if 0.0 <= s < 1.0 else 0.0)


@dataclass(frozen=True)
class SinePulse:
    """``u(t) = amplitude sin(2 pi t / duration)`` on ``[0, duration)``: zero net impulse."""

    amplitude: float
    duration: float          # s

    def __call__(self, t: float) -> float:
        return self.amplitude * math.sin(2.0 * math.pi * t / self.duration) if 0.0 <= t < self.duration else 0.0

    def rate(self, t: float) -> float:
        """du/dt [unit/s]."""
        w = 2.0 * math.pi / self.duration
        return self.amplitude * w * math.cos(w * t) if 0.0 <= t < self.duration else 0.0


@dataclass(frozen=True)
class Step:
    """``u(t) = amplitude`` for ``t >= start``, else 0."""

    amplitude: float
    start: float = 0.0       # s

    def __call__(self, t: float) -> float:
        return self.amplitude if t >= self.start else 0.0

    def rate(self, t: float) -> float:
        """du/dt: zero (a step at a sample instant is a jump between held values, not a rate)."""
        return 0.0


@dataclass(frozen=True)
class Ramp:
    """``u(t) = initial + slope (t - start)`` on ``[start, end]``, constant outside (continuous)."""

    slope: float             # unit/s
    start: float = 0.0       # s
    end: float = math.inf    # s
    initial: float = 0.0

    def __call__(self, t: float) -> float:
        return self.initial + self.slope * (min(max(t, self.start), self.end) - self.start)

    def rate(self, t: float) -> float:
        """du/dt [unit/s]."""
        return self.slope if self.start <= t < self.end else 0.0


@dataclass(frozen=True)
class Zero:
    """``u(t) = 0``."""

    def __call__(self, t: float) -> float:
        return 0.0

    def rate(self, t: float) -> float:
        return 0.0


@dataclass(frozen=True)
class MinimumJerk:
    """Reference ``r(t) = angle s(t / duration)``, ``s = 10 s^3 - 15 s^4 + 6 s^5``; and its rate."""

    angle: float             # rad
    duration: float          # s

    def __call__(self, t: float) -> tuple[float, float]:
        s = min(max(t / self.duration, 0.0), 1.0)
        ref = self.angle * (10 * s**3 - 15 * s**4 + 6 * s**5)
        rate = (self.angle * (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration
                if 0.0 <= t < self.duration else 0.0)
        return ref, rate


# -- laws: what both sides call once per period --------------------------------------------
class InputLaw(Protocol):
    """A law evaluated once per hold period.

    ``names`` are its channels; ``feedback`` tells the simulators whether the
    law reads the observation (open-loop laws do not, which spares building it
    every period); ``__call__`` returns one value per channel.
    """

    names: tuple[str, ...]
    period: float
    feedback: bool

    def reset(self) -> None: ...

    def __call__(self, k: int, t: float, observation: Mapping[str, float]) -> np.ndarray: ...


def held_samples(law: InputLaw, n: int) -> np.ndarray:
    """The ``(n, channels)`` held values of an open-loop law, exactly as ``law(k, ...)`` gives them."""
    if law.feedback:
        raise ValueError("a feedback law has no precomputed samples")
    law.reset()
    fast = getattr(law, "samples", None)
    if fast is not None:
        return fast(n)
    return np.array([law(k, k * law.period, {}) for k in range(n)], float).reshape(n, len(law.names))


def held_rates(law: InputLaw, n: int) -> np.ndarray:
    """The ``(n, channels)`` time derivatives that go with :func:`held_samples`: what a model
    that needs its inputs' rates (``input_rates="supplied"``) is given over each period.

    An open-loop law's channel gives its signal's ``rate(t)`` at the period's sample instant
    (the midpoint); a :class:`Held` law (a user's file) the jump into each period spread over
    it, ``(v_k - v_k-1) / Ts`` (0 in the first period: both sides start at ``v_0``).  A feedback
    law, or a signal without ``rate``, has none (ValueError naming the channel).
    """
    rates = getattr(law, "rates", None)
    if law.feedback or rates is None:
        raise ValueError(f"the law {type(law).__name__} gives no input rates (a feedback law "
                         "cannot: feed its rates as ordinary inputs)")
    law.reset()
    return np.asarray(rates(n), float).reshape(n, len(law.names))


@dataclass
class OpenLoop:
    """Open-loop law: each channel's signal sampled at the middle of each hold period."""

    channels: Mapping[str, Callable[[float], float]]
    period: float
    feedback = False

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.channels)

    def reset(self) -> None:
        pass

    def __call__(self, k: int, t: float, observation: Mapping[str, float]) -> np.ndarray:
        tm = midpoint(k, self.period)
        return np.array([float(s(tm)) for s in self.channels.values()])

    def rates(self, n: int) -> np.ndarray:
        """The ``(n, channels)`` rates ``signal.rate(t)`` at the periods' sample instants."""
        missing = [k for k, sig in self.channels.items() if not callable(getattr(sig, "rate", None))]
        if missing:
            raise ValueError(f"channel {missing[0]!r}: its signal has no rate(t), which a model "
                             "fed its inputs' rates needs")
        times = [midpoint(k, self.period) for k in range(n)]
        return np.array([[float(sig.rate(tm)) for sig in self.channels.values()] for tm in times],
                        float).reshape(n, len(self.channels))

    def samples(self, n: int) -> np.ndarray:
        """The ``(n, channels)`` values of periods ``0 .. n-1``, equal to ``n`` calls (no array per call).

        Signals that are plain values (frozen dataclasses of numbers, such as
        :class:`RaisedCosinePulse`) are sampled once per process: a scenario's sides all
        sample the same law, and a sweep's variants too.  A copy is returned.  Any other
        callable (a function, a closure, an object with state) is sampled on every call,
        so that a change of it is always seen.
        """
        key = tuple(self.channels.items())
        if all(_is_value(sig) for _, sig in key):
            return _sample_once(key, float(self.period), int(n)).copy()
        return _sample(key, float(self.period), int(n))


def _is_value(signal) -> bool:
    """A frozen dataclass whose fields are numbers or strings: equal ones sample equally."""
    params = getattr(type(signal), "__dataclass_params__", None)
    return bool(params is not None and params.frozen and all(
        type(getattr(signal, f.name)) in (int, float, str, bool)
        for f in dataclasses.fields(signal)))


def _sample(channels: tuple, period: float, n: int) -> np.ndarray:
    times = [midpoint(k, period) for k in range(n)]
    out = np.empty((n, len(channels)))
    for j, (_, s) in enumerate(channels):
        out[:, j] = [float(s(tm)) for tm in times]
    return out


@functools.lru_cache(maxsize=16)
def _sample_once(channels: tuple, period: float, n: int) -> np.ndarray:
    out = _sample(channels, period, n)
    out.setflags(write=False)
    return out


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
    output: str
    sign: float = -1.0
    feedback = True
    _integral: float = field(default=0.0, repr=False)

    @property
    def names(self) -> tuple[str, ...]:
        return (self.output,)

    def reset(self) -> None:
        self._integral = 0.0

    def __call__(self, k: int, t: float, observation: Mapping[str, float]) -> np.ndarray:
        err = self.target - observation[self.observable]
        self._integral += err * self.period
        return np.array([self.sign * (self.kp * err + self.ki * self._integral)])


@dataclass
class PDTracking:
    """Sampled PD law tracking a reference: ``u = kp (r - y) + kd (r' - y')`` at ``t_k``."""

    kp: float                # N m / rad
    kd: float                # N m s / rad
    reference: Callable[[float], tuple[float, float]]
    period: float
    angle: str               # observable names of y and y'
    rate: str
    output: str
    feedback = True

    @classmethod
    def critically_damped(cls, inertia: float, bandwidth: float, reference, period: float,
                          angle: str, rate: str, output: str) -> "PDTracking":
        """Gains placing both closed-loop poles of a bare inertia at ``-bandwidth`` (1/s)."""
        return cls(inertia * bandwidth**2, 2.0 * inertia * bandwidth, reference, period,
                   angle, rate, output)

    @property
    def names(self) -> tuple[str, ...]:
        return (self.output,)

    def reset(self) -> None:
        pass

    def __call__(self, k: int, t: float, observation: Mapping[str, float]) -> np.ndarray:
        ref, rate = self.reference(t)
        return np.array([self.kp * (ref - observation[self.angle])
                         + self.kd * (rate - observation[self.rate])])


@dataclass
class Held:
    """Given held values (a user's input file or array): ``values[k]`` over period ``k``.

    Parameters
    ----------
    names : tuple of str
        One name per column (actuator names of the MJCF).
    values : ndarray, shape (n, len(names))
    period : float
        The hold period [s]; the law is defined for ``k < n`` only.
    """

    names: tuple[str, ...]
    values: np.ndarray
    period: float
    feedback = False

    def __post_init__(self):
        self.values = np.asarray(self.values, float).reshape(len(self.values), len(self.names))

    def reset(self) -> None:
        pass

    def __call__(self, k: int, t: float, observation: Mapping[str, float]) -> np.ndarray:
        return self.values[k].copy()

    def rates(self, n: int) -> np.ndarray:
        """The jump into each period spread over it, ``(v_k - v_k-1) / Ts`` (:func:`held_rates`)."""
        v = self.values[:n]
        out = np.zeros_like(v)
        out[1:] = np.diff(v, axis=0) / self.period
        return out
