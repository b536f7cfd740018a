"""Disk cache of the Sphericle's derived artefacts (generated right-hand sides, sympy results).

Everything goes through :func:`analytic.held.store.cached` (one folder, SHA-256
integrity header, atomic writes) under a key made of the name, the generator's
environment (:func:`analytic.held.codegen.environment_key`: Python, sympy and numba
versions and the generator's source) and the source text of every module of this
package: a warm start neither derives nor compiles, and any edit of the derivation
(or of anything else in this package) rebuilds.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

_PACKAGE = Path(__file__).resolve().parent


def key_source(name: str) -> str:
    """Everything an artefact ``name`` of this package depends on."""
    from analytic.held.codegen import package_key_source
    return package_key_source(f"sphericle {name}", _PACKAGE)


def cached_rhs(name: str, build: Callable[[], str], python: bool = False):
    """The compiled ``rhs`` of the generated module text ``build()`` (numba's cache beside it);
    ``python=True``: the same text as plain Python, without numba
    (:func:`analytic.held.codegen.load_rhs_python`)."""
    from analytic.held.codegen import load_rhs, load_rhs_python
    from analytic.held.store import cached
    entry = cached(key_source(f"rhs {name}"), build, tag=f"sphericle_{name}")
    return load_rhs_python(entry) if python else load_rhs(entry)


def cached_sympy(name: str, derive: Callable[[], object]):
    """The sympy object ``derive()`` returns, stored as its ``srepr`` and read back."""
    import sympy as sp

    from analytic.held.store import cached
    entry = cached(key_source(f"sympy {name}"), lambda: sp.srepr(derive()), tag=f"sphericle_{name}",
                   suffix=".txt")
    # the text is our own srepr, verified against its SHA-256 header by cached()
    return eval(entry.text, dict(vars(sp)))     # noqa: S307
