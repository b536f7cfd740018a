"""How much in-plane traction the two inclined plate contacts can carry: a modelling choice.

The ball touches each plate at a corner line a distance d out of the mid-plane;
its centre is rho = sqrt(R^2 - d^2) from the outline in the plane, so each
contact normal is tilted by atan(d / rho) (49 deg here) out of the plane.  In the
basis (t, n, e_y) (outline tangent, in-plane outward normal, motor axis), the
contact at y = +-d pushes on the ball along

    u_+- = (0, rho, -+d) / R            (normal, f_n each)

and its friction lies in the contact plane, spanned by t and the *lateral*
direction l_+- = (0, d, +-rho) / R (f_t along t, f_l along l), within the cone
f_t^2 + f_l^2 <= mu^2 f_n^2.  Moment balance about t and n (the planar ball does
not tip) makes both contacts carry the same f_n, f_t and f_l, so the in-plane
normal force and the traction are

    N = 2 (f_n rho + f_l d) / R,        T = 2 f_t.

For a given N the split between f_n and f_l is *statically indeterminate*: rigid
statics does not say how much lateral friction the wedge holds.  Two readings:

* **zero lateral friction** (f_l = 0, the analytic model's choice): f_n = N R / (2 rho),
  so ``|T| <= mu (R / rho) N`` (:func:`zero_lateral_limit`).
* **rigid-body bound** (the largest T any admissible split allows): with
  f_n = (N R / 2 - f_l d) / rho, maximise T^2 / 4 = mu^2 f_n^2 - f_l^2 over f_l.
  The stationary point f_l* = -mu^2 d (N R / 2) / (rho^2 - mu^2 d^2) (inward lateral
  friction, which loads the normals) is a maximum only if mu d < rho, and gives
  ``|T| <= mu (R / rho) N / sqrt(1 - (mu d / rho)^2)`` (:func:`rigid_body_limit`).
  For mu >= rho / d (0.868 here; the bundled mu = 1 is above) the quadratic in f_l
  opens upwards: the wedge *jams*, T is unbounded by statics and only N -> 0 ends
  rolling (the limit is infinite).

Both are checked against a numerical maximisation of the full six-force statics
(asymmetric forces allowed) in ``tests/test_butterfly_derivation.py``.  Pure numerics.
"""
from __future__ import annotations

import math


def rolling_radius(ball_radius: float, half_distance: float) -> float:
    """rho = sqrt(R^2 - d^2) [m]."""
    return math.sqrt(ball_radius**2 - half_distance**2)


def jam_friction(ball_radius: float, half_distance: float) -> float:
    """rho / d: the friction coefficient from which the wedge jams (dimensionless)."""
    return rolling_radius(ball_radius, half_distance) / half_distance


def zero_lateral_limit(mu: float, ball_radius: float, half_distance: float) -> float:
    """|T| / N with no lateral friction at the contacts: mu R / rho (dimensionless)."""
    return mu * ball_radius / rolling_radius(ball_radius, half_distance)


def rigid_body_limit(mu: float, ball_radius: float, half_distance: float) -> float:
    """Largest |T| / N over every statically admissible lateral friction (dimensionless).

    ``mu (R / rho) / sqrt(1 - (mu d / rho)^2)`` for mu < rho / d, ``inf`` (jammed wedge) otherwise.
    """
    rho = rolling_radius(ball_radius, half_distance)
    k = mu * half_distance / rho
    if k >= 1.0:
        return math.inf
    return zero_lateral_limit(mu, ball_radius, half_distance) / math.sqrt(1.0 - k * k)
