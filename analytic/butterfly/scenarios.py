"""Inputs of the butterfly cross-validation scenarios (one signal object feeds both sides).

All torques in N m, times in s. Open-loop signals are callables u(t); feedback
laws are callables u(t, x) with x = [theta, beta, theta_dot, beta_dot] (only the
frame's angle and rate are used: the law is what an encoder-based PD would do).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SinePulse:
    """u = amplitude sin(2 pi t / duration) for 0 <= t < duration: a smooth, zero-impulse pulse."""
    amplitude: float
    duration: float

    def __call__(self, t):
        return self.amplitude * np.sin(2.0 * np.pi * t / self.duration) if 0.0 <= t < self.duration else 0.0


@dataclass(frozen=True)
class SineSquaredPulse:
    """u = amplitude sin^2(pi t / duration) for 0 <= t < duration (net impulse amplitude*duration/2)."""
    amplitude: float
    duration: float

    def __call__(self, t):
        return self.amplitude * np.sin(np.pi * t / self.duration) ** 2 if 0.0 <= t < self.duration else 0.0


@dataclass(frozen=True)
class MinimumJerkTurn:
    """Reference theta_ref(t) = angle * s(t/duration), s = 10 s^3 - 15 s^4 + 6 s^5."""
    angle: float
    duration: float

    def __call__(self, t):
        s = min(max(t / self.duration, 0.0), 1.0)
        ref = self.angle * (10 * s**3 - 15 * s**4 + 6 * s**5)
        rate = self.angle * (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration if 0.0 <= t < self.duration else 0.0
        return ref, rate


@dataclass(frozen=True)
class PDTracking:
    """u = kp (theta_ref - theta) + kd (theta_ref' - theta'), gains in N m/rad and N m s/rad."""
    kp: float
    kd: float
    reference: MinimumJerkTurn

    @classmethod
    def critically_damped(cls, frame_inertia, bandwidth, reference):
        """Gains placing both closed-loop poles of the bare frame at -bandwidth (1/s)."""
        return cls(frame_inertia * bandwidth**2, 2.0 * frame_inertia * bandwidth, reference)

    def __call__(self, t, x):
        ref, rate = self.reference(t)
        return self.kp * (ref - x[0]) + self.kd * (rate - x[2])
