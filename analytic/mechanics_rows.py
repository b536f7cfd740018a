"""A generated :class:`~analytic.mechanics.MechanicsModel` over many states at once (numpy).

A model from ``from_kane`` or ``from_lagrange`` is a generated module
(:func:`analytic.mechanics_code.source`) of straight-line functions: the full mass matrix and
forcing, the velocity constraints.  Run on arrays (:func:`analytic.held.rows.function_rows`),
they give the model's right-hand side and mass matrix at every state of a batch: the same
arithmetic as :func:`analytic.mechanics_code.assemble`, the linear solves batched (LAPACK per
state, as one state's).  The equation check uses them as a speed-up and compares them with
the one-state forms; a model whose code cannot run on arrays, or that is not generated
(``from_function``), has none.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np

from .held.rows import function_rows


@dataclass(frozen=True)
class ManyForms:
    """``rhs(T, X, U, p) -> dX/dt`` (N, n_state) and ``mass(T, X, U, p)`` (N, n_speeds,
    n_speeds) or None, for ``T`` (N,), ``X`` (N, n_state), ``U`` (N, n_inputs)."""

    rhs: Callable[..., np.ndarray]
    mass: Callable[..., np.ndarray] | None


def many_forms(model) -> ManyForms | None:
    """The many-state forms of a generated model, or None."""
    return None if model._source is None else _forms(model._source)


@lru_cache(maxsize=16)
def _forms(text: str) -> ManyForms | None:
    ns: dict = {"__name__": "mechanics_rows_model"}
    exec(compile(text, "<generated model>", "exec"), ns)   # the text assemble() ran
    R = ns["RECIPE"]
    n_full, n_in, n_dep = R["n_full"], R["n_input_args"], R["n_dep"]
    order = np.asarray(R["order"], int)
    names = ["mass_full", "forcing_full"] + (["cons_a", "cons_b"] if n_dep else [])
    rows = {k: function_rows(ns[k]) for k in names}
    if any(f is None for f in rows.values()):
        return None

    def args(T, X, DEP, U, p):
        return (T, *X.T, *DEP.T, *U[:, :n_in].T, *p)

    def dependent(T, X, U, p):
        if not n_dep:
            return np.zeros((len(X), 0))
        a = args(T, X, np.zeros((len(X), n_dep)), U, p)
        return _solve_small(rows["cons_a"](*a), rows["cons_b"](*a), n_dep)

    def full(T, X, U, p):
        T, X = np.asarray(T, float), np.asarray(X, float)
        U = np.asarray(U, float).reshape(len(X), -1)
        a = args(T, X, dependent(T, X, U, p), U, p)
        M = rows["mass_full"](*a).reshape(len(X), n_full, n_full)
        return M, rows["forcing_full"](*a)

    def rhs(T, X, U, p):
        M, f = full(T, X, U, p)
        return np.linalg.solve(M, f[:, :, None])[:, :, 0][:, order]

    mass = None
    if R["mass"] == "kane":
        n, npi, ind, dcols = R["n_kq"], len(R["ind"]), R["ind"], R["dcols"]

        def mass(T, X, U, p):
            K = full(T, X, U, p)[0][:, n:, n:]
            kd, A = K[:, ind], K[:, npi:]
            out = kd[:, :, ind]
            if dcols:
                out = out - kd[:, :, dcols] @ np.linalg.solve(A[:, :, dcols], A[:, :, ind])
            return out
    elif R["mass"] == "lagrange":
        n, perm = R["n_kq"], R["perm"]

        def mass(T, X, U, p):
            K = full(T, X, U, p)[0][:, n:2 * n, n:2 * n]
            return K[:, perm][:, :, perm]
    return ManyForms(rhs, mass)


def _solve_small(A: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """``A x = -b`` at every row, ``A`` (N, n * n) row-major: the arithmetic of
    :func:`analytic.mechanics_code._solve_small`."""
    if n == 1:
        return (-b[:, 0] / A[:, 0])[:, None]
    if n == 2:
        det = A[:, 0] * A[:, 3] - A[:, 1] * A[:, 2]
        return np.column_stack([(-b[:, 0] * A[:, 3] + b[:, 1] * A[:, 1]) / det,
                                (-b[:, 1] * A[:, 0] + b[:, 0] * A[:, 2]) / det])
    return np.linalg.solve(A.reshape(-1, n, n), -b[:, :, None])[:, :, 0]
