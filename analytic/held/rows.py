"""Generated straight-line functions evaluated over many states at once, with numpy.

The printed right-hand sides (:func:`.codegen.rhs_source`, compiled by numba) and the plain-Python
functions (:func:`.codegen.python_functions`) are straight-line code: assignments of
arithmetic and ``math`` functions of their arguments.  Run with numpy arrays in place of the
scalars and numpy's functions in place of ``math``'s, the same code evaluates every state at
once.  Each element gets the same operations in the same order; the elementary functions
(sin, cos...) are numpy's instead of the C library's, which may differ in the last bit.  A
function whose code uses any other global (a helper, a loop over a matrix) is refused (None),
and its caller evaluates it state by state.
"""
from __future__ import annotations

import builtins
import types
from typing import Callable

import numpy as np

#: ``math``'s names and their numpy counterparts (elementwise over arrays)
_NUMPY = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "asin": np.arcsin, "acos": np.arccos,
          "atan": np.arctan, "atan2": np.arctan2, "sinh": np.sinh, "cosh": np.cosh,
          "tanh": np.tanh, "exp": np.exp, "expm1": np.expm1, "log": np.log, "log1p": np.log1p,
          "log10": np.log10, "sqrt": np.sqrt, "fabs": np.abs, "hypot": np.hypot,
          "copysign": np.copysign, "floor": np.floor, "ceil": np.ceil, "pi": np.pi, "e": np.e}


class _ArrayMath:
    """Stands for the ``math`` module: its functions, elementwise."""

    def __getattr__(self, name):
        try:
            return _NUMPY[name]
        except KeyError:
            raise AttributeError(f"math.{name} has no elementwise counterpart here") from None


def _rebound(fn) -> types.FunctionType | None:
    """``fn``'s code with ``math`` (and names imported from it) bound to numpy's; None when the
    code uses another global."""
    py = getattr(fn, "py_func", fn)          # a numba dispatcher's Python function
    if not isinstance(py, types.FunctionType) or py.__closure__:
        return None
    scope = {"__builtins__": builtins, "math": _ArrayMath()}
    for name in py.__code__.co_names:
        if name in py.__globals__ and name != "math":
            value = py.__globals__[name]
            if name not in _NUMPY or value is not getattr(__import__("math"), name, None):
                return None
            scope[name] = _NUMPY[name]
    return types.FunctionType(py.__code__, scope, py.__name__, py.__defaults__)


def rhs_rows(rhs) -> Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None:
    """``rows(T, X, U, p) -> dX/dt`` (N, n_x) of a generated ``rhs(t, x, u, p, out)``, or None.

    Division by zero gives inf or nan, as numba's ``error_model="numpy"`` does."""
    body = _rebound(rhs)
    if body is None:
        return None

    def rows(T, X, U, p):
        X = np.asarray(X, float)
        out = np.empty_like(X)
        with np.errstate(all="ignore"):
            body(np.asarray(T, float), X.T, np.asarray(U, float).T, np.asarray(p, float), out.T)
        return out
    return rows


def function_rows(fn) -> Callable[..., np.ndarray] | None:
    """``rows(*args) -> (N, k)`` of a generated ``fn(*scalars) -> tuple of k``, each argument
    an (N,) array or a scalar, or None."""
    body = _rebound(fn)
    if body is None:
        return None

    def rows(*args):
        with np.errstate(all="ignore"):
            values = body(*args)
        n = max((np.size(a) for a in args), default=1)
        return np.column_stack([np.broadcast_to(np.asarray(v, float), (n,)) for v in values])
    return rows


def as_rows(fn) -> Callable[..., np.ndarray]:
    """:func:`function_rows` of ``fn``, or, where its code cannot run on arrays, ``fn`` called
    state by state (the same rows, slower)."""
    rows = function_rows(fn)
    if rows is not None:
        return rows

    def by_state(*args):
        n = max((np.size(a) for a in args), default=1)
        cols = [np.broadcast_to(np.asarray(a, float), (n,)) for a in args]
        return np.array([fn(*(c[k] for c in cols)) for k in range(n)], float).reshape(n, -1)
    return by_state


def rhs_by_state(rhs, T, X, U, p) -> np.ndarray:
    """``dX/dt`` (N, n_x) of any ``rhs(t, x, u, p, out)`` (a compiled one), called row by row."""
    X = np.ascontiguousarray(X, float)
    U = np.ascontiguousarray(U, float)
    out = np.empty_like(X)
    for k in range(len(X)):
        rhs(float(T[k]), X[k], U[k], p, out[k])
    return out
