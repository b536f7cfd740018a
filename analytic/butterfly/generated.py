"""The butterfly's derived numeric functions as generated source, cached on disk.

The sympy derivations of :mod:`.reduced` (model 1, both rolling-term variants) and
:mod:`.excess` (model 2) take seconds; their numeric functions are printed once, with the
common subexpressions and the printer of ``sympy.lambdify(..., modules="math", cse=True)``
(the same text, so the same values: tested), into modules kept by
:func:`analytic.held.store.cached`:

``butterfly_<group>_py``   plain Python (``math``): the Python backend, the sliding phase and
                           the checks; executed from the verified text
``butterfly_<group>_nb``   the same functions under ``numba.njit`` (built from the ``_py`` text,
                           not derived again), ``rhs(t, x, u, p, out)`` for :mod:`analytic.held`
                           and ``outputs`` (the observables along a run); imported by
                           :func:`analytic.held.codegen.load_rhs`, numba's cache beside the file

Groups: ``model1_centre``, ``model1_outline`` (functions ``mh``, ``out`` of
:func:`.reduced.compiled`) and ``model2`` (``G``, ``Gd``, ``P`` of :func:`.excess.compiled`).

Right-hand sides (``u = [tau]`` [N m], ``p`` from :func:`parameter_vector`):

* model 1, ``x = [theta, beta, theta', beta']``: ``M q'' = [u, 0] - h`` by Cramer's rule,
  the arithmetic of :func:`.reduced.make_rhs`;
* model 2, ``x = [q, q']`` (10,): the index-1 KKT system with Baumgarte stabilisation of
  :func:`.excess.make_rhs`, solved by Gaussian elimination with partial pivoting; the
  centre-path arc length s_p(beta) of the residual Phi_3 is the Fourier series of
  :meth:`.geometry.Outline.centre_path_arc_length`, coefficients in ``p``.

Cache key: the tag, :func:`analytic.held.codegen.environment_key` (Python, sympy and numba
versions, the generator's source) and the source text of every module of this package, so
an edit of the derivation (or of anything else here) rebuilds and stale code is never
served; a warm start neither derives nor compiles. Writes are atomic and a file failing
its checksum is rebuilt (rules of :mod:`analytic.held.codegen`).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from analytic.held.abi import RHS_SIGNATURE_TEXT
from analytic.held.codegen import load_rhs, package_key_source
from analytic.held.store import CacheEntry, cached

GROUPS = ("model1_centre", "model1_outline", "model2")
FLAVOURS = ("py", "nb")
#: model-2 parameter layout: params.vector(), alpha [1/s], gamma(0) [rad], arc-length coefficients [m]
MODEL2_ALPHA, MODEL2_GAMMA0, MODEL2_ARC = 8, 9, 10
#: every module of this package, all in the key (a test checks the list against the folder)
SOURCES = ("__init__", "excess", "generated", "geometry", "params", "reduced", "simulate", "sliding",
           "symbolic", "thesis", "traction")
_FOLDER = __file__[:-len("generated.py")]
_JIT = "@numba.njit(cache=True, error_model='numpy')"


def key_source(group: str, flavour: str) -> str:
    """Everything the generated module ``(group, flavour)`` depends on (hashed into its name)."""
    return package_key_source(f"butterfly {group} {flavour}", _FOLDER, SOURCES)


def _check(group: str, flavour: str) -> None:
    if group not in GROUPS or flavour not in FLAVOURS:
        raise ValueError(f"unknown generated module {group!r}/{flavour!r}: groups {GROUPS}, "
                         f"flavours {FLAVOURS}")


def _printer():
    """sympy's Python printer with the settings ``lambdify(modules="math")`` uses."""
    from sympy.printing.pycode import PythonCodePrinter
    return PythonCodePrinter({"fully_qualified_modules": False, "inline": True,
                              "allow_unknown_functions": True, "user_functions": {}})


def _lambdified(name: str, args, exprs) -> tuple[str, set[str]]:
    """The text ``sympy.lambdify(args, tuple(exprs), modules="math", cse=True)`` executes, as
    ``def name``, and the math names it uses (a test checks it against lambdify, value for value)."""
    import sympy as sp
    pr = _printer()
    subs, reduced = sp.cse(tuple(exprs), list=False)
    lines = [f"def {name}({', '.join(a.name for a in args)}):"]
    lines += [f"    {pr.doprint(v)} = {pr.doprint(e)}" for v, e in subs]
    lines.append(f"    return ({', '.join(pr.doprint(e) for e in reduced)},)")
    return "\n".join(lines) + "\n", set(pr.module_imports.get("math", ()))


@lru_cache(maxsize=None)
def _functions(group: str) -> tuple[tuple[str, set[str]], ...]:
    """((source, math names), ...) of a group's functions, from the sympy derivation (cold path)."""
    from . import symbolic as S
    if group == "model2":
        from .excess import derive
        d = derive()
        q, qd = tuple(d["q"]), tuple(d["qd"])
        G, Gd, P, n = d["G"], d["Gdqd"], d["P"], d["n_world"]
        return (_lambdified("G", q + qd + S.PARAMS, [G[i, j] for i in range(3) for j in range(5)]),
                _lambdified("Gd", q + qd + S.PARAMS, list(Gd)),
                _lambdified("P", (S.th, S.be) + S.PARAMS, [P[0], P[1], n[0], n[1]]))
    from .reduced import output_exprs
    mh, out = output_exprs(group.split("_", 1)[1])
    args = (S.th, S.be, S.thd, S.bed) + S.PARAMS
    return _lambdified("mh", args, mh), _lambdified("out", args, out)


def _header(group: str, flavour: str) -> list[str]:
    what = "plain Python" if flavour == "py" else "numba"
    return ['"""Generated by analytic.butterfly.generated; do not edit (the key covers its source).',
            "", f"Butterfly robot, {group}: {what} functions of the sympy derivation.", '"""']


def python_source(group: str) -> str:
    """Text of the plain-Python module of ``group`` (derives on first call in a process)."""
    funcs = _functions(group)
    names = sorted(set().union(*(m for _, m in funcs)))
    imports = [f"from math import {', '.join(names)}  # noqa: F401"] if names else []
    return "\n".join(_header(group, "py") + imports + ["", ""] + ["\n\n".join(src for src, _ in funcs)])


def _split(text: str) -> tuple[list[str], list[str]]:
    """(import lines, top-level ``def`` blocks) of a generated plain-Python module."""
    imports, blocks = [], []
    for line in text.splitlines():
        if line.startswith("from math import"):
            imports.append(line)
        elif line.startswith("def "):
            blocks.append([line])
        elif blocks and line.strip():
            blocks[-1].append(line)
    return imports, ["\n".join(b) for b in blocks]


_MODEL1_RHS = '''
@numba.njit(cache=True, error_model='numpy')
def _accel(x, tau, p, out):
    """Model 1: x = [theta, beta, theta', beta'], torque tau; M q'' = [tau, 0] - h (Cramer)."""
    m00, m01, m11, h0, h1 = _mh(x[0], x[1], x[2], x[3], p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7])
    r0, r1 = tau - h0, -h1
    det = m00 * m11 - m01 * m01
    out[0] = x[2]
    out[1] = x[3]
    out[2] = (m11 * r0 - m01 * r1) / det
    out[3] = (m00 * r1 - m01 * r0) / det


@numba.njit(RHS_SIGNATURE_TEXT, cache=True, error_model='numpy')
def rhs(t, x, u, p, out):
    """Model 1: x' for x = [theta, beta, theta', beta'], u = [tau]."""
    _accel(x, u[0], p, out)


@numba.njit(cache=True, error_model='numpy')
def outputs(X, U, p, res):
    """Per sample i (state X[i], torque U[i]): res[i] = (P_x, P_z, omega_b, energy, F_x, F_z,
    n_x, n_z, N, T): ball centre, spin, T + V, contact force (world), normal, its projections."""
    m, g = p[3], p[6]
    d = np.empty(4)
    for i in range(X.shape[0]):
        x = X[i]
        Px, Pz, w, E, cx, cz, j00, j01, j10, j11, nx, nz = _out(x[0], x[1], x[2], x[3], p[0], p[1],
                                                              p[2], p[3], p[4], p[5], p[6], p[7])
        _accel(x, U[i], p, d)
        ax = j00 * d[2] + j01 * d[3] + cx
        az = j10 * d[2] + j11 * d[3] + cz
        Fx, Fz = m * ax, m * az + m * g
        res[i, 0], res[i, 1], res[i, 2], res[i, 3] = Px, Pz, w, E
        res[i, 4], res[i, 5], res[i, 6], res[i, 7] = Fx, Fz, nx, nz
        res[i, 8] = Fx * nx + Fz * nz
        res[i, 9] = Fx * nz - Fz * nx
'''

_MODEL2_RHS = '''
ALPHA, GAMMA0, ARC = {alpha}, {gamma0}, {arc}


@numba.njit(cache=True, error_model='numpy')
def _centre_arc(beta, p):
    """s_p(beta) = s_c(beta) + rho (gamma(beta) - gamma(0)), m; s_c from its Fourier series."""
    a, b, rho = p[0], p[1], p[2]
    acc = 0.0
    for k in range(1, p.size - ARC):
        acc += p[ARC + k] * math.sin(2.0 * k * beta) / (2.0 * k)
    s = p[ARC] * beta + acc
    gamma = beta - math.atan(2.0 * b * math.sin(2.0 * beta) / (a - b * math.cos(2.0 * beta)))
    return s + rho * (gamma - p[GAMMA0])


@numba.njit(cache=True, error_model='numpy')
def _solve(A, r):
    """A z = r by Gaussian elimination with partial pivoting; z into r (A is overwritten)."""
    n = r.size
    for j in range(n):
        piv, big = j, abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > big:
                piv, big = i, abs(A[i, j])
        if piv != j:
            for k in range(n):
                A[j, k], A[piv, k] = A[piv, k], A[j, k]
            r[j], r[piv] = r[piv], r[j]
        for i in range(j + 1, n):
            f = A[i, j] / A[j, j]
            if f != 0.0:
                for k in range(j + 1, n):
                    A[i, k] -= f * A[j, k]
                r[i] -= f * r[j]
    for j in range(n - 1, -1, -1):
        acc = r[j]
        for k in range(j + 1, n):
            acc -= A[j, k] * r[k]
        r[j] = acc / A[j, j]


@numba.njit(cache=True, error_model='numpy')
def _kkt(x, tau, p, r):
    """Model 2: r = [q'' (5), lam (3)] for x = [theta, x_b, z_b, phi_b, beta, rates], torque tau."""
    a, b, rho, m, J_b, J_f, g, c = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]
    alpha = p[ALPHA]
    Gt = _G(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], a, b, rho, m, J_b, J_f, g, c)
    Gd = _Gd(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], a, b, rho, m, J_b, J_f, g, c)
    Px, Pz, _, _ = _P(x[0], x[4], a, b, rho, m, J_b, J_f, g, c)
    res = (x[1] - Px, x[2] - Pz, rho * (x[3] - x[0]) - _centre_arc(x[4], p))
    G = np.empty(15)          # G may hold integer literals: copied with constant indices
{copy}
    K = np.zeros((8, 8))
    K[0, 0], K[1, 1], K[2, 2], K[3, 3] = J_f, m, m, J_b
    for i in range(3):
        gq = 0.0
        for j in range(5):
            gij = G[5 * i + j]
            K[j, 5 + i] = -gij
            K[5 + i, j] = gij
            gq += gij * x[5 + j]
        r[5 + i] = -Gd[i] - 2.0 * alpha * gq - alpha * alpha * res[i]
    r[0], r[1], r[2], r[3], r[4] = tau - c * x[5], 0.0, -m * g, 0.0, 0.0
    _solve(K, r)


@numba.njit(RHS_SIGNATURE_TEXT, cache=True, error_model='numpy')
def rhs(t, x, u, p, out):
    """Model 2: x' for x = [q, q'] (10,), u = [tau]; KKT with Baumgarte."""
    r = np.empty(8)
    _kkt(x, u[0], p, r)
    for j in range(5):
        out[j] = x[5 + j]
        out[5 + j] = r[j]


@numba.njit(cache=True, error_model='numpy')
def outputs(X, U, p, res):
    """Per sample i (state X[i], torque U[i]): res[i] = (N, T, Phi_1, Phi_2, Phi_3): the in-plane
    contact force along the world normal and tangent (from lam[0:2]) and the constraint residual."""
    a, b, rho, m, J_b, J_f, g, c = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]
    r = np.empty(8)
    for i in range(X.shape[0]):
        x = X[i]
        _kkt(x, U[i], p, r)
        Px, Pz, nx, nz = _P(x[0], x[4], a, b, rho, m, J_b, J_f, g, c)
        res[i, 0] = r[5] * nx + r[6] * nz
        res[i, 1] = r[5] * nz - r[6] * nx
        res[i, 2] = x[1] - Px
        res[i, 3] = x[2] - Pz
        res[i, 4] = rho * (x[3] - x[0]) - _centre_arc(x[4], p)
'''


def numba_source(group: str) -> str:
    """Text of the numba module of ``group``: the functions of its plain-Python module (from the
    cache: no second derivation) jitted under a leading underscore, ``rhs`` and ``outputs``."""
    imports, funcs = _split(entry(group, "py").text)
    jitted = "\n\n\n".join(f"{_JIT}\ndef _{src[4:]}" for src in funcs)
    if group == "model2":
        copy = "\n".join(f"    G[{i}] = Gt[{i}]" for i in range(15))
        tail = _MODEL2_RHS.format(alpha=MODEL2_ALPHA, gamma0=MODEL2_GAMMA0, arc=MODEL2_ARC, copy=copy)
    else:
        tail = _MODEL1_RHS
    lines = _header(group, "nb") + ["import math", "", "import numba", "import numpy as np"] + imports
    lines += ["", f"RHS_SIGNATURE_TEXT = {RHS_SIGNATURE_TEXT!r}", "", "", jitted, "", tail]
    return "\n".join(lines)


def entry(group: str, flavour: str) -> CacheEntry:
    """The verified cache file of ``(group, flavour)``, built (derived) if missing or corrupted."""
    _check(group, flavour)
    build = python_source if flavour == "py" else numba_source
    return cached(key_source(group, flavour), lambda: build(group), tag=f"butterfly_{group}_{flavour}")


@lru_cache(maxsize=None)
def python_module(group: str) -> dict:
    """The plain-Python functions of ``group`` (a namespace dict), executed from the verified text
    of the cache file (compiled under the file's name, line numbers as in the file)."""
    e = entry(group, "py")
    ns = {"__name__": e.path.stem, "__file__": str(e.path)}
    exec(compile("\n" + e.text, str(e.path), "exec"), ns)
    return ns


@lru_cache(maxsize=None)
def compiled_module(group: str) -> dict:
    """The numba module of ``group`` (its namespace: ``rhs``, ``outputs``), imported from the cache
    by :func:`analytic.held.codegen.load_rhs` (numba's own cache beside it: a warm start does not
    compile)."""
    return load_rhs(entry(group, "nb")).py_func.__globals__


def compiled_rhs(group: str):
    """The numba ``rhs(t, x, u, p, out)`` of ``group``."""
    return compiled_module(group)["rhs"]


def parameter_vector(group: str, params, alpha: float | None = None) -> np.ndarray:
    """``p`` of the compiled rhs of ``group``.

    Model 1: ``params.vector()`` = (a, b, rho [m], m [kg], J_b, J_f [kg m^2], g [m/s^2],
    c [N m s/rad]). Model 2 appends the Baumgarte rate ``alpha`` [1/s] (required), the normal
    angle gamma(0) [rad] and the outline's arc-length Fourier coefficients [m]
    (:meth:`.geometry.Outline.arc_length_coefficients`).
    """
    _check(group, "nb")
    base = np.array(params.vector(), dtype=float)
    if group != "model2":
        if alpha is not None:
            raise ValueError("alpha is a model-2 parameter")
        return base
    if alpha is None:
        raise ValueError("model 2 needs the Baumgarte rate alpha [1/s]")
    o = params.outline
    return np.concatenate([base, [float(alpha), float(o.normal_angle(0.0))], o.arc_length_coefficients()])
