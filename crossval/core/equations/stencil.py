"""Derivatives by central differences, each with a stated error bound.

The check differentiates the system's state map where the system gives no closed form: the
Jacobian of ``qvel`` in the speeds (exact for a map affine in them, to rounding), and the
time derivative of ``qvel`` (or of ``qpos``) along the model's flow.  A derivative of a
smooth function ``f(s)`` at ``s = 0`` is taken with the tenth-order central stencil

    D10(h) = sum_k w_k (f(k h) - f(-k h)) / h,   k = 1..5,
    w = (5/6, -5/21, 5/84, -5/504, 1/1260)

whose error is O(h^10) plus rounding.  Its bound, per component, is Richardson's estimate
of the truncation error from the same stencil at twice the step,
``|D10(h) - D10(2h)| / (2^10 - 1)`` (valid in the asymptotic range, which the step choice
keeps), plus the rounding bound ``eps sum |w_k| (|f(kh)| + |f(-kh)|) / h``.  The step is
chosen from a few candidates as the one with the smallest bound.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

EPS = np.finfo(float).eps
W10 = np.array([5.0 / 6.0, -5.0 / 21.0, 5.0 / 84.0, -5.0 / 504.0, 1.0 / 1260.0])


def central(f: Callable[[float], np.ndarray], h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(D10(h), bound)`` of ``f'(0)``: the tenth-order estimate and its error bound (one row of
    :func:`central_rows`)."""
    at = {k: (np.atleast_1d(np.asarray(f(k * h), float))[None],
              np.atleast_1d(np.asarray(f(-k * h), float))[None]) for k in POINTS}
    d, b = central_rows(at, np.array([h], float))
    return d[0], b[0]


def best_step(f: Callable[[float], np.ndarray], steps: Sequence[float]
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """``(derivative, bound, step)`` for the candidate step with the smallest largest bound
    (one row of :func:`best_rows`)."""
    m = np.atleast_1d(np.asarray(f(0.0), float)).size
    d, b, h = best_rows(lambda rows, hs: tuple(v[None] for v in central(f, float(hs[0]))),
                        [tuple(steps)], m)
    return d[0], b[0], float(h[0])


def flow_steps(rate_scale: float) -> tuple[float, ...]:
    """Candidate steps [s] for a derivative along a flow whose rates are about ``rate_scale``
    (1/s: the largest coordinate rate); the tenth-order stencil's error (truncation plus
    rounding) is smallest near 0.01-0.03 of the flow's time scale, and its widest point (10
    steps) stays within a third of it."""
    base = 1.0 / (1.0 + abs(rate_scale))
    return tuple(base * c for c in (0.03, 0.012))


#: the multiples of the step at which :func:`central` evaluates ``f`` (each at +- k h)
POINTS = (1, 2, 3, 4, 5, 6, 8, 10)


def central_rows(at: dict[int, tuple[np.ndarray, np.ndarray]], h: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`central` for many rows at once, with the same arithmetic (the same bits):
    ``at[k] = (f(k h), f(-k h))``, each (R, m), for ``k`` in :data:`POINTS`; ``h`` (R,)."""
    h = np.asarray(h, float)[:, None]
    d1 = sum(w * (at[k][0] - at[k][1]) for w, k in zip(W10, (1, 2, 3, 4, 5))) / h
    d2 = sum(w * (at[k][0] - at[k][1]) for w, k in zip(W10, (2, 4, 6, 8, 10))) / (2.0 * h)
    rounding = EPS * sum(abs(w) * (np.abs(at[k][0]) + np.abs(at[k][1]))
                         for w, k in zip(W10, (1, 2, 3, 4, 5))) / h
    return d1, np.abs(d1 - d2) / (2.0 ** 10 - 1.0) + rounding


def best_rows(central_at: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
              candidates: Sequence[Sequence[float]], m: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`best_step` for many rows: ``candidates[r]`` the steps of row ``r``;
    ``central_at(rows, h)`` gives ``(D10, bound)`` of those rows at steps ``h``.
    Returns ``(derivative, bound, step)``, (R, m), (R, m), (R,)."""
    R = len(candidates)
    d, b, step = np.zeros((R, m)), np.zeros((R, m)), np.zeros(R)
    worst = np.full(R, np.inf)
    for c in range(max((len(s) for s in candidates), default=0)):
        rows = np.array([r for r in range(R) if len(candidates[r]) > c], int)
        h = np.array([candidates[r][c] for r in rows], float)
        dc, bc = central_at(rows, h)
        wc = np.max(bc, axis=1, initial=0.0) if m else np.zeros(len(rows))
        take = wc < worst[rows] if c else np.ones(len(rows), bool)
        r = rows[take]
        d[r], b[r], step[r], worst[r] = dc[take], bc[take], h[take], wc[take]
    return d, b, step
