"""The butterfly's right-hand sides at many states at once (numpy), for the equation check.

The arithmetic of the generated modules' ``rhs(t, x, u, p, out)`` (:mod:`.generated`), written
over arrays of states (one row per state):

* model 1: ``M q'' = [tau, 0] - h`` by Cramer's rule, with ``(M, h)`` from the generated ``mh``
  run on arrays (:func:`analytic.held.rows.as_rows`);
* model 2: the index-1 KKT system with Baumgarte stabilisation, assembled at every row from the
  generated ``G``, ``G'q'`` and ``P`` and solved by LAPACK (``numpy.linalg.solve``) in place of
  the module's own Gaussian elimination; the centre path's arc length from the same Fourier
  coefficients in ``p``.

Each is a second implementation of its one-state form, and the equation check compares the two
(:mod:`crossval.core.equations.many`); a test compares them over many states.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from analytic.held.rows import as_rows

from . import excess, reduced
from .generated import MODEL2_ALPHA, MODEL2_ARC, MODEL2_GAMMA0

Rows = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def model1_rows(variant: str = "centre") -> Rows:
    """``rows(T, X, U, p) -> dX/dt`` (N, 4) of model 1 (``variant`` its rolling rule), X rows
    [theta, beta, theta', beta'], U rows [tau] N m, p = :func:`.reduced.parameter_vector`."""
    mh = as_rows(reduced.compiled(variant)[0])

    def rows(T, X, U, p):
        X, U = np.asarray(X, float), np.asarray(U, float)
        m = mh(*X[:, :4].T, *p[:8])
        m00, m01, m11, h0, h1 = m.T
        r0, r1 = U[:, 0] - h0, -h1
        out = np.empty_like(X)
        with np.errstate(all="ignore"):
            det = m00 * m11 - m01 * m01
            out[:, 2] = (m11 * r0 - m01 * r1) / det
            out[:, 3] = (m00 * r1 - m01 * r0) / det
        out[:, 0], out[:, 1] = X[:, 2], X[:, 3]
        return out
    return rows


def centre_arc(beta: np.ndarray, p: np.ndarray) -> np.ndarray:
    """s_p(beta) = s_c(beta) + rho (gamma(beta) - gamma(0)) [m] at every beta, from the arc-length
    Fourier coefficients of model 2's ``p``."""
    a, b, rho = p[0], p[1], p[2]
    beta = np.asarray(beta, float)
    k = np.arange(1, p.size - MODEL2_ARC)
    s = p[MODEL2_ARC] * beta + (p[MODEL2_ARC + k] * np.sin(2.0 * np.multiply.outer(beta, k))
                                / (2.0 * k)).sum(axis=-1)
    gamma = beta - np.arctan(2.0 * b * np.sin(2.0 * beta) / (a - b * np.cos(2.0 * beta)))
    return s + rho * (gamma - p[MODEL2_GAMMA0])


def model2_rows() -> Rows:
    """``rows(T, X, U, p) -> dX/dt`` (N, 10) of model 2, X rows [q (5), q' (5)], U rows [tau]
    N m, p = :func:`.excess.parameter_vector`."""
    G_rows, Gd_rows, P_rows = (as_rows(f) for f in excess.compiled())

    def rows(T, X, U, p):
        X, U = np.asarray(X, float), np.asarray(U, float)
        n = len(X)
        a, b, rho, m, J_b, J_f, g, c = p[:8]
        alpha = p[MODEL2_ALPHA]
        G = G_rows(*X.T, *p[:8]).reshape(n, 3, 5)
        Gd = Gd_rows(*X.T, *p[:8])
        P = P_rows(X[:, 0], X[:, 4], *p[:8])
        res = np.column_stack([X[:, 1] - P[:, 0], X[:, 2] - P[:, 1],
                               rho * (X[:, 3] - X[:, 0]) - centre_arc(X[:, 4], p)])
        K = np.zeros((n, 8, 8))
        K[:, 0, 0], K[:, 1, 1], K[:, 2, 2], K[:, 3, 3] = J_f, m, m, J_b
        K[:, :5, 5:] = -np.swapaxes(G, 1, 2)
        K[:, 5:, :5] = G
        r = np.zeros((n, 8))
        r[:, 0], r[:, 2] = U[:, 0] - c * X[:, 5], -m * g
        r[:, 5:] = -Gd - 2.0 * alpha * np.einsum("kij,kj->ki", G, X[:, 5:]) - alpha * alpha * res
        return np.column_stack([X[:, 5:], _solve(K, r)[:, :5]])
    return rows


def _solve(K: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``K z = r`` at every row; a row whose K is singular gets NaN (as the generated
    elimination gives inf or NaN there), not an error for the whole batch."""
    try:
        return np.linalg.solve(K, r[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        out = np.full(r.shape, np.nan)
        for k in range(len(K)):
            try:
                out[k] = np.linalg.solve(K[k], r[k])
            except np.linalg.LinAlgError:
                pass
        return out
