"""Measured outline error of the MJCF plates: where the capsule chain puts the ball centre.

For each outline angle beta the ball centre of the MuJoCo twin sits, along the
exact normal n(beta), at the in-plane offset s where its distance to the nearest
capsule axis equals R + r_e, i.e. (the axes being at y = +-w) where the in-plane
distance to the axis polyline equals rho' = sqrt((R + r_e)^2 - w^2). The chord
ripple is s - rho (exact path: s = rho)::

        exact centre path  ------------.----------   s = rho
        polyline locus     ---.__.---'   '---.__.-  s = rho + ripple
                                (convex: dips at the chord middles,
                                 concave: creases at the vertices)

The in-plane lever arm from the ball centre to the contact point is
rho' R / (R + r_e) = rho for every capsule, so the pieces do not change the
rolling radius; only the contact direction turns piecewise (by at most half the
vertex angle gamma' h).

Measured on the compiled model (geom positions and orientations), not on the
generator's intentions.
"""
from __future__ import annotations

import mujoco
import numpy as np

from analytic.butterfly.params import Params
from crossval.core.errors import ModelError

from .model import chain_order, edge_capsules


def capsule_axes(model: mujoco.MjModel, params: Params):
    """In-plane (x, z) axis segments (A, B) of the front plate's capsules, sorted by beta, and w.

    The same colliding capsules that :func:`~crossval.systems.butterfly.model.read_params` checks (closed, contiguous,
    mirrored chains), via :func:`~crossval.systems.butterfly.model.edge_capsules`.
    """
    frame = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "frame")
    _, A, B = edge_capsules(model, frame)
    front = 0.5 * (A[:, 1] + B[:, 1]) > 0
    A, B = A[front], B[front]
    order = chain_order(A, B)
    return A[order][:, [0, 2]], B[order][:, [0, 2]], float(np.mean(np.r_[A[:, 1], B[:, 1]]))


def _stadium_intervals(c, n, A, B, r):
    """Where the lines ``c + s n`` (c, n (N, 2), n unit) run inside the stadiums of radius ``r``
    around the segments (A, B) (N, k, 2): ``(s_in, s_out)`` (N, k), empty as ``(inf, -inf)``.

    A stadium is the union of its two end discs and its rectangle, all convex: the line's
    interval in it spans the pieces' intervals (which overlap), from the smallest entry to the
    largest exit."""
    c, n = c[:, None, :], n[:, None, :]
    lo = np.full(A.shape[:2], np.inf)
    hi = np.full(A.shape[:2], -np.inf)
    for E in (A, B):                               # |c + s n - E| = r: s^2 + 2 b s + q = 0
        b = np.sum(n * (c - E), axis=-1)
        q = np.sum((c - E) ** 2, axis=-1) - r * r
        disc = b * b - q
        root = np.sqrt(np.where(disc > 0.0, disc, 0.0))
        lo = np.where(disc > 0.0, np.minimum(lo, -b - root), lo)
        hi = np.where(disc > 0.0, np.maximum(hi, -b + root), hi)
    L = np.linalg.norm(B - A, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):   # zero length: NaN, its discs count
        u = (B - A) / L[..., None]
    e = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    s_lo, s_hi = np.full(L.shape, -np.inf), np.full(L.shape, np.inf)
    for axis, low, high in ((u, 0.0, L), (e, -r, r)):   # low < (c + s n - A) . axis < high
        a0, a1 = np.sum((c - A) * axis, axis=-1), np.sum(n * axis, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (low - a0) / a1, (high - a0) / a1
        parallel = a1 == 0.0
        inside = (a0 > low) & (a0 < high)
        s_lo = np.where(parallel, np.where(inside, s_lo, np.inf), np.maximum(s_lo, np.minimum(t1, t2)))
        s_hi = np.where(parallel, np.where(inside, s_hi, -np.inf), np.minimum(s_hi, np.maximum(t1, t2)))
    rect = s_lo < s_hi
    return np.where(rect, np.minimum(lo, s_lo), lo), np.where(rect, np.maximum(hi, s_hi), hi)


def _locus(c, n, A, B, r, start):
    """The end of the stretch of each line ``c + s n`` inside the union of the stadiums that
    ``s = start`` (N,) lies in: the ball centre's offset where it leaves the capsules' reach,
    coming from inside (a farther stretch beyond a gap is not the locus), and whether ``start``
    lies in any stadium at all."""
    s_in, s_out = _stadium_intervals(c, n, A, B, r)
    end = start.copy()
    for _ in range(A.shape[1]):                  # each pass can only join one more interval
        covering = (s_in < end[:, None]) & (s_out > end[:, None])
        new = np.max(np.where(covering, s_out, end[:, None]), axis=1)
        if np.array_equal(new, end):
            break
        end = new
    return end, np.any((s_in < start[:, None]) & (s_out > start[:, None]), axis=1)


def centre_locus_ripple(model: mujoco.MjModel, params: Params, n_samples: int = 20000, neighbours: int = 4):
    """Ripple s(beta) - rho of the ball-centre locus on the capsule chain, m.

    Returns (beta, ripple): beta uniform over [-pi, pi). The offset s is where the line along
    the normal leaves the union of the nearby capsules' stadiums (the in-plane reach rho' of
    each axis segment), in closed form: each stadium's interval from its end discs' and
    rectangle's, joined from the bracket's low end rho - 1e-4 m outwards. A ripple that
    reaches the bracket (|s - rho| >= 1e-4 m, five times the position aim) is not measured
    but raised as :class:`~crossval.core.errors.ModelError`.
    """
    o = params.outline
    A, B, w = capsule_axes(model, params)
    R, re = params.ball_radius, params.edge_radius
    rho_axis = np.sqrt((R + re) ** 2 - w * w)
    mids = np.arctan2(0.5 * (A[:, 0] + B[:, 0]), 0.5 * (A[:, 1] + B[:, 1]))
    beta = np.linspace(-np.pi, np.pi, n_samples, endpoint=False)
    idx = np.searchsorted(mids, beta)
    cand = (idx[:, None] + np.arange(-neighbours, neighbours)[None, :]) % len(A)
    Ac, Bc = A[cand], B[cand]
    c, n = o.contact_point(beta), o.outward_normal(beta)
    bracket = 1e-4
    s, inside = _locus(c, n, Ac, Bc, rho_axis, np.full(beta.size, params.rho - bracket))
    # outside the capsules' reach already at the bracket's low end: the ripple reaches it
    ripple = np.where(inside, np.minimum(s, params.rho + bracket), params.rho - bracket) - params.rho
    worst = float(np.abs(ripple).max())
    if worst > bracket * (1 - 1e-9):
        raise ModelError(params.source or "<model>", f"the capsule chain's ball-centre locus leaves the "
                         f"+-{bracket:g} m measuring bracket around the exact path (pieces too coarse or "
                         f"edge radius too large): chord ripple >= {worst:.3g} m")
    return beta, ripple
