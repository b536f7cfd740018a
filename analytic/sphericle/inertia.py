"""The dynamic model's ``Mbar(R_u)`` and ``n1 + n2`` as generated code kept in the disk cache.

``mass_matrix(r_u, p)`` [kg m^2] and ``forces(r_u, nu, p)`` [N m] evaluate route A of
:mod:`.derivation` (``Mbar dnu/dt + n1 + n2 = Fbar u``) at the cart orientation ``r_u``
(3 x 3), the quasi-velocities ``nu`` [rad/s] and the parameters ``p`` in
:data:`.params.PARAM_NAMES` order: the inertia and forcing the equation-level check compares
with MuJoCo's.  ``forces(..., printed_n=True)`` drops the nu_j^2 terms as the print's
N_i(j,j) = 0 claims (the deliberately wrong variant).  Printed once as ``lambdify(modules=
"math", cse=True)`` prints them (:func:`analytic.held.codegen.python_functions`), keyed by
the source of every module of this package: a warm start does not import sympy.
"""
from __future__ import annotations

from functools import cache

import numpy as np

from analytic.held.codegen import python_functions
from analytic.held.rows import function_rows

from .cache import key_source


def _build():
    from .derivation import drop_squared_terms, kane_symbolic
    s = kane_symbolic()
    rs, nus, ps = tuple(s["R"]), tuple(s["nu"]), tuple(s["params"])
    return [("mbar", rs + ps, list(s["Mbar"])),
            ("forces", rs + nus + ps, list(s["n1"] + s["n2"])),
            ("forces_printed_n", rs + nus + ps, list(drop_squared_terms(s["n1"], nus) + s["n2"]))]


@cache
def _functions() -> dict:
    return python_functions(key_source("inertia and forces"), _build, tag="sphericle_inertia")


def mass_matrix(r_u: np.ndarray, p) -> np.ndarray:
    """``Mbar`` (4, 4) [kg m^2] at cart orientation ``r_u``; ``p`` in PARAM_NAMES order."""
    return np.array(_functions()["mbar"](*np.ravel(r_u), *p), float).reshape(4, 4)


def forces(r_u: np.ndarray, nu, p, printed_n: bool = False) -> np.ndarray:
    """``n1 + n2`` (4,) [N m]: velocity terms and gravity, at ``r_u`` and ``nu``."""
    fn = _functions()["forces_printed_n" if printed_n else "forces"]
    return np.array(fn(*np.ravel(r_u), *nu, *p), float)


def mass_matrices(r_u: np.ndarray, p) -> np.ndarray:
    """:func:`mass_matrix` at many orientations: ``r_u`` (N, 3, 3) -> (N, 4, 4), the same
    generated code run on arrays (:func:`analytic.held.rows.function_rows`)."""
    rows = function_rows(_functions()["mbar"])
    r = np.asarray(r_u, float).reshape(-1, 9)
    if rows is None:
        return np.array([mass_matrix(m, p) for m in r]).reshape(-1, 4, 4)
    return rows(*r.T, *p).reshape(-1, 4, 4)


def forces_rows(r_u: np.ndarray, nu: np.ndarray, p, printed_n: bool = False) -> np.ndarray:
    """:func:`forces` at many states: ``r_u`` (N, 3, 3), ``nu`` (N, 4) -> (N, 4)."""
    fn = _functions()["forces_printed_n" if printed_n else "forces"]
    rows = function_rows(fn)
    r = np.asarray(r_u, float).reshape(-1, 9)
    nu = np.asarray(nu, float)
    if rows is None:
        return np.array([forces(m, v, p, printed_n) for m, v in zip(r, nu)]).reshape(-1, 4)
    return rows(*r.T, *nu.T, *p)
