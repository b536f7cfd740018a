"""Generated straight-line functions evaluated over many states at once, with numpy.

The printed right-hand sides (:func:`.codegen.rhs_source`, compiled by numba) and the plain-Python
functions (:func:`.codegen.python_functions`) are straight-line code: assignments of
arithmetic and ``math`` functions of their arguments.  Run with numpy arrays in place of the
scalars and numpy's functions in place of ``math``'s, the same code evaluates every state at
once.  Each element gets the same operations in the same order; the elementary functions
(sin, cos...) are numpy's instead of the C library's, which may differ in the last bit.  A
function whose code is not straight-line (a jump, a loop, a conditional expression, nested
code) or uses any other global or builtin (a helper, ``min``) is refused (None), and its
caller evaluates it state by state.
"""
from __future__ import annotations

import dis
import math
import sys
import types
from functools import lru_cache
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


#: the builtins straight-line generated code may call (elementwise on arrays)
_BUILTINS = {"abs": abs}


#: the opcodes that jump or loop (every name with JUMP in it, FOR_ITER, SEND)
_JUMPS = frozenset(op for op, name in enumerate(dis.opname)
                   if "JUMP" in name or name in ("FOR_ITER", "SEND"))
_LOAD_GLOBAL, _EXTENDED_ARG = dis.opmap["LOAD_GLOBAL"], dis.EXTENDED_ARG
#: since 3.11 LOAD_GLOBAL's argument is the name's index shifted left by one
_GLOBAL_SHIFT = 1 if sys.version_info >= (3, 11) else 0


@lru_cache(maxsize=256)
def _scan(code: types.CodeType) -> tuple[bool, frozenset]:
    """(straight-line: no jump, loop or nested code; the names the code loads as globals or
    builtins), read from the raw bytecode (``dis``'s instruction objects cost ~4 ms for a
    generated function of a few hundred lines)."""
    raw, names, ext, straight = code.co_code, set(), 0, True
    for i in range(0, len(raw), 2):
        op, arg = raw[i], raw[i + 1] | ext
        if op == _EXTENDED_ARG:
            ext = arg << 8
            continue
        ext = 0
        if op in _JUMPS:
            straight = False
        elif op == _LOAD_GLOBAL:
            names.add(code.co_names[arg >> _GLOBAL_SHIFT])
    if any(isinstance(c, types.CodeType) for c in code.co_consts):
        straight = False
    return straight, frozenset(names)


def _rebound(fn) -> types.FunctionType | None:
    """``fn``'s code with ``math`` and the functions imported from it (under any name) bound to
    numpy's; None when the code is not straight-line or uses any other global or builtin."""
    py = getattr(fn, "py_func", fn)          # a numba dispatcher's Python function
    if not isinstance(py, types.FunctionType) or py.__closure__:
        return None
    straight, names = _scan(py.__code__)
    if not straight:
        return None
    scope = {"__builtins__": dict(_BUILTINS), "math": _ArrayMath()}
    by_identity = {id(getattr(math, k)): k for k in _NUMPY if hasattr(math, k)}
    for name in names:
        if name == "math":
            if py.__globals__.get("math") is not math:
                return None
        elif name in py.__globals__:
            key = by_identity.get(id(py.__globals__[name]))
            if key is None or getattr(math, key) is not py.__globals__[name]:
                return None
            scope[name] = _NUMPY[key]
        elif name not in _BUILTINS:
            return None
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

