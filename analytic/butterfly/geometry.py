"""Exact geometry of the butterfly robot's 8-shaped outline and of the ball-centre path.

Plane and angles (the frame's plane is the world x-z plane, the motor axis is +y)::

            z (frame's vertical axis)
            ^        ball centre p = c + rho n
            |   beta   o
            |  ---->  / n (outward normal)
            | /      *  c(beta) = delta(beta) [sin beta, cos beta]
            |/        \\
     -------O----------> x
            |
   (the outline delta(beta) = a - b cos(2 beta), thesis eq. 4.2, a = 0.1095 m, b = 0.0405 m)

``beta`` is the polar angle of the *contact point* c, measured from the frame's
vertical axis towards +x, i.e. a positive rotation about +y (the same sense as
the frame angle ``theta`` and the ball's spin about +y). All lengths in m.

With ``delta' = d delta / d beta`` and the unit vectors
``e_r = [sin b, cos b]``, ``e_b = [cos b, -sin b]`` (the direction of
increasing beta):

* contact point        c(beta) = delta e_r
* tangent              c'(beta) = delta' e_r + delta e_b, speed |c'| = sqrt(delta^2 + delta'^2)
* outward normal       n = (delta e_r - delta' e_b) / |c'| = [sin gamma, cos gamma]
* normal angle         gamma(beta) = beta - atan(delta' / delta)
* ball-centre path     p(beta) = c + rho n, rho = sqrt(R^2 - d^2) the *effective
                       rolling radius* (ball radius R, half-distance d between the
                       two plates' contact lines)
* since n' = gamma' t, p' = (|c'| + rho gamma') t: the centre path is parallel
  to the outline and its arc-length rate is  s_p'(beta) = |c'| + rho gamma'.
  It is positive (no cusp) as long as rho is smaller than the smallest radius of
  curvature of the concave dips (0.0512 m at beta = 0 for the thesis outline).

Rolling without slip (derivation).  In the frame (rotating with theta), let the
ball spin relative to the frame with rate w_rel about +y. The ball's material
point at the contact, c = p - rho n, must have zero velocity relative to the
plate::

    v_rel(p) + w_rel e_y x (-rho n) = 0.

In the x-z plane ``e_y x n = +t`` for our orientation (n = [sin g, cos g],
t = [cos g, -sin g], the unit tangent towards increasing beta), so
``e_y x (-rho n) = -rho t``, ``v_rel(p) = rho w_rel t`` and, with ``v_rel(p) = s_p' beta' t``,

    rho * w_rel = d s_p / dt         (s_p = arc length of the BALL-CENTRE path)

The absolute spin is ``omega_b = theta' + s_p'(beta) beta' / rho``; integrated,
``rho (phi_b - theta) - s_p(beta) = const``: the no-slip condition of this
planar rolling problem is holonomic. The variant with the *outline* arc length
``s_c`` instead of ``s_p`` differs by ``rho gamma'``: it is the ball's rotation
measured relative to the turning normal, not relative to the frame, and
omits the "coin-rotation" term. Check with a coin of radius rho rolling round a
fixed circle of radius a: the centre-path rule gives (a + rho)/rho turns per
revolution (2 for equal coins, the classic coin-rotation paradox), the outline
rule a/rho (1 turn, wrong).

Arc lengths are computed from the Fourier series of the pi-periodic speed
|c'(beta)| (exponentially convergent, machine precision with 256 modes), so
s_c(beta) and s_p(beta) = s_c(beta) + rho (gamma(beta) - gamma(0)) are closed
forms in beta and cost a few microseconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

__all__ = ["Outline"]


@dataclass(frozen=True)
class Outline:
    """The plate outline delta(beta) = a - b cos(2 beta) and the ball-centre path.

    Parameters
    ----------
    a, b : float
        Outline coefficients, m (thesis eq. 4.2: a = 0.1095, b = 0.0405).
    rho : float
        Effective rolling radius, m: distance of the ball centre from the
        outline along the normal, sqrt(R^2 - d^2).
    n_modes : int
        Fourier modes of the speed |c'(beta)| used for the arc lengths.
    """

    a: float
    b: float
    rho: float
    n_modes: int = 256
    _coef: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not (self.a > abs(self.b) >= 0.0 and self.rho > 0.0):
            raise ValueError(f"need a > |b| >= 0 and rho > 0, got a={self.a}, b={self.b}, rho={self.rho}")
        # |c'| is even and pi-periodic: |c'| = sum_k A_k cos(2 k beta).
        m = 4 * self.n_modes
        beta = np.pi * np.arange(m) / m
        coef = np.fft.rfft(self.outline_speed(beta)).real / m
        coef[1:] *= 2.0
        object.__setattr__(self, "_coef", coef[: self.n_modes + 1])

    # ------------------------------------------------------------------ outline
    def delta(self, beta):
        """Distance from the frame centre to the outline, m."""
        return self.a - self.b * np.cos(2.0 * beta)

    def ddelta(self, beta):
        """d delta / d beta, m/rad."""
        return 2.0 * self.b * np.sin(2.0 * beta)

    def d2delta(self, beta):
        """d^2 delta / d beta^2, m/rad^2."""
        return 4.0 * self.b * np.cos(2.0 * beta)

    def contact_point(self, beta):
        """Contact point c(beta) in frame coordinates [x, z], m. Shape (..., 2)."""
        d = self.delta(beta)
        return np.stack([d * np.sin(beta), d * np.cos(beta)], axis=-1)

    def outline_speed(self, beta):
        """|dc/dbeta| = sqrt(delta^2 + delta'^2), m/rad."""
        return np.hypot(self.delta(beta), self.ddelta(beta))

    def normal_angle(self, beta):
        """Angle gamma of the outward normal n = [sin gamma, cos gamma], continuous in beta."""
        return beta - np.arctan(self.ddelta(beta) / self.delta(beta))

    def dnormal_angle(self, beta):
        """d gamma / d beta = curvature * |c'| (negative in the concave dips)."""
        d, d1, d2 = self.delta(beta), self.ddelta(beta), self.d2delta(beta)
        return (d * d + 2.0 * d1 * d1 - d * d2) / (d * d + d1 * d1)

    def dnormal_angle_rate(self, beta):
        """d^2 gamma / d beta^2, 1/rad (the derivative of :meth:`dnormal_angle`)."""
        d, d1, d2 = self.delta(beta), self.ddelta(beta), self.d2delta(beta)
        d3 = -8.0 * self.b * np.sin(2.0 * beta)
        num, den = d * d + 2.0 * d1 * d1 - d * d2, d * d + d1 * d1
        dnum, dden = 2.0 * d * d1 + 3.0 * d1 * d2 - d * d3, 2.0 * d * d1 + 2.0 * d1 * d2
        return (dnum * den - num * dden) / (den * den)

    def outline_speed_rate(self, beta):
        """d|c'|/d beta, m/rad (the derivative of :meth:`outline_speed`)."""
        d, d1, d2 = self.delta(beta), self.ddelta(beta), self.d2delta(beta)
        return (d * d1 + d1 * d2) / np.hypot(d, d1)

    def curvature(self, beta):
        """Signed curvature of the outline, 1/m (positive where convex)."""
        return self.dnormal_angle(beta) / self.outline_speed(beta)

    def outward_normal(self, beta):
        """Unit outward normal n(beta), frame coordinates [x, z]. Shape (..., 2)."""
        g = self.normal_angle(beta)
        return np.stack([np.sin(g), np.cos(g)], axis=-1)

    def unit_tangent(self, beta):
        """Unit tangent t towards increasing beta, t = [cos gamma, -sin gamma]."""
        g = self.normal_angle(beta)
        return np.stack([np.cos(g), -np.sin(g)], axis=-1)

    # -------------------------------------------------------------- centre path
    def centre_path(self, beta, offset=None):
        """Ball-centre path p = c + offset n (offset defaults to rho), m."""
        off = self.rho if offset is None else offset
        return self.contact_point(beta) + off * self.outward_normal(beta)

    def centre_path_speed(self, beta, offset=None):
        """s_p'(beta) = |c'| + rho gamma', m/rad."""
        off = self.rho if offset is None else offset
        return self.outline_speed(beta) + off * self.dnormal_angle(beta)

    def centre_path_speed_rate(self, beta, offset=None):
        """d s_p'/d beta = d|c'|/d beta + rho gamma'', m/rad."""
        off = self.rho if offset is None else offset
        return self.outline_speed_rate(beta) + off * self.dnormal_angle_rate(beta)

    def outline_arc_length(self, beta):
        """Outline arc length s_c from beta = 0 to beta (signed), m."""
        beta = np.asarray(beta, float)
        k = np.arange(1, self._coef.size)
        s = self._coef[0] * beta
        s = s + np.sum(self._coef[1:] * np.sin(2.0 * k * beta[..., None]) / (2.0 * k), axis=-1)
        return s

    def arc_length_coefficients(self) -> np.ndarray:
        """Fourier coefficients A_k [m] of the outline speed, |c'| = sum_k A_k cos(2 k beta),
        k = 0 ... n_modes, so that s_c(beta) = A_0 beta + sum_k A_k sin(2 k beta) / (2 k) (a copy)."""
        return self._coef.copy()

    def centre_path_arc_length(self, beta, offset=None):
        """Ball-centre path arc length s_p from beta = 0 to beta, m."""
        off = self.rho if offset is None else offset
        return self.outline_arc_length(beta) + off * (self.normal_angle(beta) - self.normal_angle(0.0))

    @cached_property
    def outline_perimeter(self) -> float:
        """Total outline length, m."""
        return float(self.outline_arc_length(2.0 * np.pi))

    @cached_property
    def centre_path_perimeter(self) -> float:
        """Total ball-centre path length, m (= outline + 2 pi rho for a closed curve)."""
        return float(self.centre_path_arc_length(2.0 * np.pi))

    @cached_property
    def min_concave_radius(self) -> float:
        """Smallest radius of curvature in the concave dips, m (inf if convex)."""
        beta = np.linspace(0.0, np.pi, 20001)
        k = self.curvature(beta)
        return float(1.0 / -k.min()) if k.min() < 0 else float("inf")

    # ---------------------------------------------------------------- inverse
    def footpoint(self, point, beta0=None, iterations=30):
        """Outline parameter beta whose normal passes through ``point`` (frame [x, z]).

        Newton iteration on (point - c(beta)) . t(beta) = 0, started at the polar
        angle of the point (or ``beta0``), which is within a few mrad of the answer
        near the outline. Returns (beta, normal_distance), normal_distance being
        (point - c) . n (equals rho on the exact centre path).
        """
        point = np.asarray(point, float)
        beta = np.arctan2(point[..., 0], point[..., 1]) if beta0 is None else np.asarray(beta0, float)
        for _ in range(iterations):
            c = self.contact_point(beta)
            r = point - c
            t = self.unit_tangent(beta)
            n = self.outward_normal(beta)
            f = np.sum(r * t, axis=-1)
            # d/dbeta [r . t] = -|c'| + (r . n)(-gamma')  (t' = -gamma' n)
            df = -self.outline_speed(beta) - np.sum(r * n, axis=-1) * self.dnormal_angle(beta)
            step = f / df
            beta = beta - step
            if np.all(np.abs(step) < 1e-15):
                break
        dist = np.sum((point - self.contact_point(beta)) * self.outward_normal(beta), axis=-1)
        return beta, dist

    def footpoint_frame(self, x: float, z: float, beta0: float | None = None, iterations: int = 30):
        """:meth:`footpoint` of one point [x, z] (frame, m) in scalar ``math`` code (the per-sample
        measurement of the twin), with the normal and the tangent at the answer.

        The same Newton iteration and stopping rule as :meth:`footpoint`. Returns
        ``(beta [rad], normal_distance [m], (n_x, n_z), (t_x, t_z), s_p'(beta) [m/rad])``.
        """
        a, b, rho = self.a, self.b, self.rho
        beta = math.atan2(x, z) if beta0 is None else float(beta0)
        for _ in range(iterations):
            s2, c2 = math.sin(2.0 * beta), math.cos(2.0 * beta)
            d, d1, d2 = a - b * c2, 2.0 * b * s2, 4.0 * b * c2
            g = beta - math.atan(d1 / d)
            nx, nz = math.sin(g), math.cos(g)
            rx, rz = x - d * math.sin(beta), z - d * math.cos(beta)
            f = rx * nz - rz * nx                                    # r . t, t = [n_z, -n_x]
            dg = (d * d + 2.0 * d1 * d1 - d * d2) / (d * d + d1 * d1)
            df = -math.hypot(d, d1) - (rx * nx + rz * nz) * dg
            step = f / df
            beta = beta - step
            if abs(step) < 1e-15:
                break
        s2, c2 = math.sin(2.0 * beta), math.cos(2.0 * beta)
        d, d1, d2 = a - b * c2, 2.0 * b * s2, 4.0 * b * c2
        g = beta - math.atan(d1 / d)
        nx, nz = math.sin(g), math.cos(g)
        dist = (x - d * math.sin(beta)) * nx + (z - d * math.cos(beta)) * nz
        speed = math.hypot(d, d1) + rho * (d * d + 2.0 * d1 * d1 - d * d2) / (d * d + d1 * d1)
        return beta, dist, (nx, nz), (nz, -nx), speed

    def radial_offset_path(self, beta, offset):
        """The thesis's offset constraint (eqs. 5.16-5.20): the ball centre at radius
        delta(alpha) + r on the ray at polar angle alpha. Returns points [x, z], m."""
        r = self.delta(beta) + offset
        return np.stack([r * np.sin(beta), r * np.cos(beta)], axis=-1)
