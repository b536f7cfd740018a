"""Numba source for right-hand sides from sympy expressions, with a verified disk cache.

``rhs_source`` prints ``dx/dt = f(t, x, u, p)`` (common subexpressions
eliminated, ``math`` functions) as a module with one function
``rhs(t, x, u, p, out)`` under ``@numba.njit(RHS_SIGNATURE_TEXT, cache=True)``.
``cached`` keeps such text on disk under a key, and ``load_rhs`` imports the
file, so that numba's own cache (``__pycache__`` beside the file) applies too:
a warm start neither derives nor compiles.

Cache rules
-----------
* Folder: ``$CROSSVAL_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/rolling-crossval``,
  else ``~/.cache/rolling-crossval``.
* Key: SHA-256 of a *key source* string that must contain everything the
  text depends on (for ``compile_rhs``: the ``srepr`` of the expressions and
  symbols, the generator's own source, the sympy, numba and Python
  versions), so a changed derivation can never be served stale code.
* Integrity: the first line of every file holds the SHA-256 of the rest; a
  file that does not match is rebuilt, never used.
* Writes are atomic: a temporary file in the same folder, then ``os.replace``.

sympy is imported only by the functions that print or hash expressions
(``rhs_source``, ``rhs_key_source``, ``compile_rhs``): a warm start, which
reads and imports cached files, never imports it (its version enters the key
through the installed distribution's metadata).
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import inspect
import os
import platform
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from functools import cache
from typing import TYPE_CHECKING, Callable, Sequence

import numba

from .abi import RHS_SIGNATURE_TEXT

if TYPE_CHECKING:
    import sympy as sp

ENV_VAR = "CROSSVAL_CACHE_DIR"
_HEADER = "# rolling-crossval cache, sha256 of the rest: "


def cache_dir() -> Path:
    """The cache folder (see module docstring); created if missing."""
    env = os.environ.get(ENV_VAR)
    if env:
        root = Path(env)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        root = Path(base) / "rolling-crossval"
    root.mkdir(parents=True, exist_ok=True)
    return root


def key_of(key_source: str) -> str:
    """Hex SHA-256 of ``key_source``."""
    return hashlib.sha256(key_source.encode()).hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """A verified cache file: ``path``, its ``text`` (without the header), ``key``,
    and ``built``: True if ``build`` ran on this call (missing or corrupted file)."""

    path: Path
    text: str
    key: str
    built: bool


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def _read_verified(path: Path) -> str | None:
    try:
        raw = path.read_text()
    except (OSError, UnicodeDecodeError):
        return None
    head, sep, body = raw.partition("\n")
    if not sep or not head.startswith(_HEADER) or head[len(_HEADER):] != _digest(body):
        return None
    return body


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(_HEADER + _digest(text) + "\n" + text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cached(key_source: str, build: Callable[[], str], *, tag: str = "gen",
           suffix: str = ".py") -> CacheEntry:
    """Text for ``key_source`` from the cache, or from ``build()`` (then stored).

    Parameters
    ----------
    key_source : str
        Everything the text depends on; hashed into the file name.
    build : callable () -> str
        Produces the text on a miss or when the stored file fails its check.
    tag : str
        File-name prefix (letters, digits, underscores: generated modules
        are imported under it).
    suffix : str
        File-name extension.
    """
    if not tag.isidentifier():
        raise ValueError(f"tag must be an identifier, got {tag!r}")
    key = key_of(key_source)
    path = cache_dir() / f"{tag}_{key[:40]}{suffix}"
    text = _read_verified(path)
    if text is not None:
        return CacheEntry(path, text, key, False)
    text = build()
    if not isinstance(text, str):
        raise TypeError(f"build() must return str, got {type(text).__name__}")
    _write_atomic(path, text)
    return CacheEntry(path, text, key, True)


def load_rhs(entry: CacheEntry):
    """Import the generated module of ``entry`` and return its compiled ``rhs``.

    The module is registered in ``sys.modules`` under its file stem (the key
    makes it unique), so loading the same entry twice is free.
    """
    name = entry.path.stem
    mod = sys.modules.get(name)
    if mod is None or getattr(mod, "__file__", None) != str(entry.path):
        spec = importlib.util.spec_from_file_location(name, entry.path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod       # before executing: numba's cache loader imports it by name
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[name]
            raise
    return mod.rhs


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
    sympy_version = importlib.metadata.version("sympy")   # = sympy.__version__, without the import
    return (f"python {platform.python_version()} sympy {sympy_version} numba {numba.__version__}"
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
