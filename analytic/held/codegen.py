"""Numba source for right-hand sides from sympy expressions, kept in the verified disk cache.

``rhs_source`` prints ``dx/dt = f(t, x, u, p)`` (common subexpressions
eliminated, ``math`` functions) as a module with one function
``rhs(t, x, u, p, out)`` under ``@numba.njit(RHS_SIGNATURE_TEXT, cache=True)``.
:func:`analytic.held.store.cached` keeps such text on disk under a key (its
rules: :mod:`analytic.held.store`), and ``load_rhs`` imports the file, so that
numba's own cache (``__pycache__`` beside the file) applies too: a warm start
neither derives nor compiles.  The key sources made here contain everything
the text depends on: for ``compile_rhs`` the ``srepr`` of the expressions and
symbols, for ``package_key_source`` the whole text of the derivation's
modules; both add the generator's own source and the sympy, numba and Python
versions (:func:`environment_key`).

sympy is imported only by the functions that print or hash expressions
(``rhs_source``, ``rhs_key_source``, ``compile_rhs``): a warm start, which
reads and imports cached files, never imports it (its version enters the key
through the installed distribution's metadata).
"""
from __future__ import annotations

import importlib.metadata
import importlib.util
import inspect
import platform
import sys
from functools import cache
from typing import TYPE_CHECKING, Sequence

from .abi import RHS_SIGNATURE_TEXT
from .private import private_folder, protect_compiled
from .store import CacheEntry, cached

if TYPE_CHECKING:
    import sympy as sp

def load_rhs(entry: CacheEntry):
    """Import the generated module of ``entry`` and return its compiled ``rhs``.

    The module is registered in ``sys.modules`` under its file stem (the key
    makes it unique), so loading the same entry twice is free.
    """
    import numba                      # the generated module is numba code: loading imports it

    name = entry.path.stem
    mod = sys.modules.get(name)
    if mod is None or getattr(mod, "__file__", None) != str(entry.path):
        if numba.config.CACHE_DIR:            # numba's files elsewhere: that folder is checked
            private_folder(numba.config.CACHE_DIR, "NUMBA_CACHE_DIR")
        # numba's index is a pickle: files of this module planted by anyone else are refused
        # before the import reads them, and numba's new files are made private after it
        protect_compiled(entry.path.parent, name)
        spec = importlib.util.spec_from_file_location(name, entry.path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod       # before executing: numba's cache loader imports it by name
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[name]
            raise
        protect_compiled(entry.path.parent, name)
    return mod.rhs


def load_rhs_python(entry: CacheEntry):
    """The ``rhs`` of ``entry`` as plain Python: the same generated text, executed without its
    numba decorator (no numba import). Slow state by state (``math`` on floats), but its
    straight-line body runs on arrays too (:func:`analytic.held.rows.rhs_rows`), which is what
    the equation check uses it for."""
    decorator = f"@numba.njit({RHS_SIGNATURE_TEXT!r}, cache=True, error_model='numpy')"
    return python_namespace(entry, (decorator,))["rhs"]


def python_namespace(entry: CacheEntry, decorators: Sequence[str]) -> dict:
    """The namespace of the numba module of ``entry`` executed as plain Python: the same text
    without ``import numba`` and without its decorator lines, each one of ``decorators`` (their
    exact text, each present; any other ``@numba`` line is refused), so that no numba is
    imported. Line numbers stay those of the file."""
    lines = entry.text.split("\n")
    stray = [ln for ln in lines if ln.lstrip().startswith("@numba") and ln not in decorators]
    if lines.count("import numba") != 1 or stray or not all(d in lines for d in decorators):
        raise ValueError(f"{entry.path}: not a module printed by this package's generators")
    drop = {"import numba", *decorators}
    text = "\n".join("" if line in drop else line for line in lines)
    ns = {"__name__": entry.path.stem + "_python", "__file__": str(entry.path)}
    exec(compile("\n" + text, str(entry.path), "exec"), ns)
    return ns


@cache
def _printer_class():
    """The sympy Python printer with ``math.`` functions and exact float literals."""
    from sympy.printing.pycode import PythonCodePrinter

    class _Printer(PythonCodePrinter):
        def __init__(self):
            super().__init__({"fully_qualified_modules": True, "standard": "python3"})

        def _print_Float(self, expr):
            return repr(float(expr))
    return _Printer


def rhs_source(exprs: Sequence[sp.Expr], states: Sequence[sp.Symbol],
               inputs: Sequence[sp.Symbol], params: Sequence[sp.Symbol],
               time: sp.Symbol | None = None, doc: str = "") -> str:
    """Module text defining ``rhs(t, x, u, p, out)`` with ``out[i] = exprs[i]``.

    ``exprs`` may use only ``time``, ``states`` (x[0], x[1] ...), ``inputs``
    (u[...]) and ``params`` (p[...]); any other free symbol is an error.
    """
    import sympy as sp
    exprs = [sp.sympify(e) for e in exprs]
    if len(exprs) != len(states):
        raise ValueError(f"{len(exprs)} expressions for {len(states)} states")
    names = {}
    for vec, syms in (("x", states), ("u", inputs), ("p", params)):
        for i, s in enumerate(syms):
            names[s] = (f"_{vec}{i}", f"{vec}[{i}]")
    if time is not None:
        names[time] = ("_t", "t")
    free = set().union(*(e.free_symbols for e in exprs)) - set(names)
    if free:
        raise ValueError(f"expressions use symbols that are not states, inputs, params or "
                         f"time: {sorted(map(str, free))}")
    local = {s: sp.Symbol(v[0], real=True) for s, v in names.items()}
    exprs = [e.xreplace(local) for e in exprs]
    subs, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    pr = _printer_class()()
    used = set().union(*(e.free_symbols for e in exprs))
    body = [f"    {local[s]} = {v[1]}" for s, v in names.items() if local[s] in used]
    body += [f"    {lhs} = {pr.doprint(rhs)}" for lhs, rhs in subs]
    body += [f"    out[{i}] = {pr.doprint(e)}" for i, e in enumerate(reduced)]
    lines = ['"""Generated by analytic.held.codegen; do not edit (the key covers its source).',
             "", doc.strip(), '"""', "import math  # noqa: F401", "", "import numba", "", "",
             f"@numba.njit({RHS_SIGNATURE_TEXT!r}, cache=True, error_model='numpy')",
             "def rhs(t, x, u, p, out):", *body, ""]
    return "\n".join(lines)


def environment_key() -> str:
    """Versions and generator source that every generated text depends on."""
    here = inspect.getsource(sys.modules[__name__])
    # the distributions' versions, without importing them (a warm start imports neither)
    sympy_version = importlib.metadata.version("sympy")
    numba_version = importlib.metadata.version("numba")
    return (f"python {platform.python_version()} sympy {sympy_version} numba {numba_version}"
            f"\n{RHS_SIGNATURE_TEXT}\n{here}")


def package_key_source(label: str, folder, names=None) -> str:
    """The key source of an artefact derived from a package's modules: their whole text.

    ``folder`` is the package's directory; ``names`` (module names without ``.py``)
    default to every module in it. Any edit of any of them changes the key, so a
    changed derivation is regenerated and never served stale.
    """
    from pathlib import Path
    folder = Path(folder)
    files = ([folder / f"{n}.py" for n in names] if names is not None
             else sorted(folder.glob("*.py")))
    parts = [label, environment_key()]
    for path in files:
        parts += [path.name, path.read_text(encoding="utf-8")]
    return "\n".join(parts)


def rhs_key_source(exprs, states, inputs, params, time=None, doc: str = "") -> str:
    """Key source of :func:`compile_rhs`: srepr of every expression and symbol, plus the
    generator (:func:`environment_key`)."""
    import sympy as sp
    parts = [sp.srepr(sp.sympify(e)) for e in exprs]
    parts += [sp.srepr(tuple(s)) for s in (states, inputs, params)]
    parts += [sp.srepr(time), doc, environment_key()]
    return "\n".join(parts)


def compile_rhs(exprs, states, inputs, params, time=None, doc: str = "", tag: str = "rhs"):
    """Compiled ``rhs(t, x, u, p, out)`` for ``exprs`` (cached by their ``srepr``)."""
    entry = cached(rhs_key_source(exprs, states, inputs, params, time, doc),
                   lambda: rhs_source(exprs, states, inputs, params, time, doc), tag=tag)
    return load_rhs(entry)


def _math_printer():
    """sympy's Python printer with the settings ``lambdify(modules="math")`` uses."""
    from sympy.printing.pycode import PythonCodePrinter
    return PythonCodePrinter({"fully_qualified_modules": False, "inline": True,
                              "allow_unknown_functions": True, "user_functions": {}})


def lambdified_source(name: str, args, exprs) -> tuple[str, set[str]]:
    """The text ``sympy.lambdify(args, tuple(exprs), modules="math", cse=True)`` executes, as
    ``def name``, and the ``math`` names it uses (same printer, same subexpressions: the same
    values as lambdify's function)."""
    import sympy as sp
    pr = _math_printer()
    subs, reduced = sp.cse(tuple(exprs), list=False)
    lines = [f"def {name}({', '.join(a.name for a in args)}):"]
    lines += [f"    {pr.doprint(v)} = {pr.doprint(e)}" for v, e in subs]
    lines.append(f"    return ({', '.join(pr.doprint(e) for e in reduced)},)")
    return "\n".join(lines) + "\n", set(pr.module_imports.get("math", ()))


def python_functions_source(functions, doc: str = "") -> str:
    """A plain-Python module of ``functions``, a sequence of ``(name, args, exprs)``."""
    blocks = [lambdified_source(name, args, exprs) for name, args, exprs in functions]
    names = sorted(set().union(*(m for _, m in blocks)))
    imports = [f"from math import {', '.join(names)}  # noqa: F401"] if names else []
    head = ['"""Generated by analytic.held.codegen; do not edit (the key covers its source).',
            "", doc.strip(), '"""']
    return "\n".join(head + imports + ["", ""] + ["\n\n".join(src for src, _ in blocks)])


def python_functions(key_source: str, build, tag: str) -> dict:
    """The namespace of a cached plain-Python module: ``build() -> [(name, args, exprs)]`` runs
    (with sympy) only on a miss; a hit executes the verified text (no sympy import)."""
    entry = cached(key_source, lambda: python_functions_source(build()), tag=tag)
    ns = {"__name__": entry.path.stem, "__file__": str(entry.path)}
    exec(compile("\n" + entry.text, str(entry.path), "exec"), ns)
    return ns
