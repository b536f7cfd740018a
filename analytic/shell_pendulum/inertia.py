"""The six formulations' mass matrices A(q), as generated code kept in the disk cache.

``mass_matrix(name, q1, q2, params)`` evaluates ``A(q)`` of eq. 5 (:mod:`.derivation`), in the
formulation's own coordinates [kg m^2]: the inertia the equation-level check compares with
MuJoCo's ``J^T M J``.  The functions are printed once from the symbolic derivation as
``lambdify(modules="math", cse=True)`` prints them (:func:`analytic.held.codegen.python_functions`),
keyed by the source of every module of this package; a warm start does not import sympy.
"""
from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from analytic.held.codegen import package_key_source, python_functions
from analytic.held.rows import function_rows

from .formulations import FORMULATIONS
from .params import ShellPendulumParams

_PACKAGE = Path(__file__).resolve().parent


def _build():
    from .derivation import PARAM_SYMBOLS, derive, q
    args = (q[0], q[1], *PARAM_SYMBOLS)
    return [(f"mass_{name}", args, list(derive(name).mass_matrix)) for name in FORMULATIONS]


@cache
def _functions() -> dict:
    return python_functions(package_key_source("shell_pendulum mass matrices", _PACKAGE),
                            _build, tag="shell_pendulum_mass")


def mass_matrix(name: str, q1: float, q2: float, params) -> np.ndarray:
    """``A(q)`` (2, 2) of formulation ``name`` at coordinates ``(q1, q2)`` [rad], kg m^2;
    ``params`` a :class:`.params.ShellPendulumParams` or its :meth:`~.ShellPendulumParams.as_tuple`."""
    fn = _functions()[f"mass_{name}"]
    p = params.as_tuple() if isinstance(params, ShellPendulumParams) else params
    return np.array(fn(q1, q2, *p), dtype=float).reshape(2, 2)


def mass_matrices(name: str, q1: np.ndarray, q2: np.ndarray, params) -> np.ndarray:
    """:func:`mass_matrix` at many coordinates at once: ``q1``, ``q2`` (N,) -> (N, 2, 2), the
    same generated code run on arrays (:func:`analytic.held.rows.function_rows`)."""
    fn = _functions()[f"mass_{name}"]
    p = params.as_tuple() if isinstance(params, ShellPendulumParams) else params
    rows = function_rows(fn)
    if rows is None:
        return np.array([mass_matrix(name, a, b, p) for a, b in zip(q1, q2)]).reshape(-1, 2, 2)
    return rows(np.asarray(q1, float), np.asarray(q2, float), *p).reshape(-1, 2, 2)
