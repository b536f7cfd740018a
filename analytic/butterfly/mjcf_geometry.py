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

from .params import Params


def capsule_axes(model: mujoco.MjModel, params: Params):
    """In-plane (x, z) axis segments (A, B) of the front plate's capsules, sorted by beta, and w."""
    frame = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "frame")
    A, B, Y = [], [], []
    for k in range(model.ngeom):
        if model.geom_bodyid[k] != frame or model.geom_type[k] != mujoco.mjtGeom.mjGEOM_CAPSULE:
            continue
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[k])
        half = model.geom_size[k, 1] * rot.reshape(3, 3)[:, 2]
        a, b = model.geom_pos[k] - half, model.geom_pos[k] + half
        if a[1] > 0:
            A.append(a[[0, 2]])
            B.append(b[[0, 2]])
            Y.append(a[1])
    A, B = np.array(A), np.array(B)
    mid = 0.5 * (A + B)
    order = np.argsort(np.arctan2(mid[:, 0], mid[:, 1]))
    return A[order], B[order], float(np.mean(Y))


def _dist_to_segments(P, A, B):
    """Distance from points P (n, 2) to segments (n, k, 2) -> (n, k)."""
    AB = B - A
    t = np.clip(np.sum((P[:, None, :] - A) * AB, axis=-1) / np.sum(AB * AB, axis=-1), 0.0, 1.0)
    Q = A + t[..., None] * AB
    return np.linalg.norm(P[:, None, :] - Q, axis=-1)


def centre_locus_ripple(model: mujoco.MjModel, params: Params, n_samples: int = 20000, neighbours: int = 4):
    """Ripple s(beta) - rho of the ball-centre locus on the capsule chain, m.

    Returns (beta, ripple): beta uniform over [-pi, pi). Bisection on s (60 halvings of
    a 2e-4 m bracket: resolution 1e-22 m, far below float precision).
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
    lo = np.full(beta.size, params.rho - 1e-4)
    hi = np.full(beta.size, params.rho + 1e-4)
    for _ in range(60):
        s = 0.5 * (lo + hi)
        d = _dist_to_segments(c + s[:, None] * n, Ac, Bc).min(axis=1)
        inside = d < rho_axis
        lo = np.where(inside, s, lo)
        hi = np.where(inside, hi, s)
    return beta, 0.5 * (lo + hi) - params.rho
