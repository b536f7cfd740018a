"""A system's scenario-independent checks cached on disk, keyed by everything they depend on.

Checks such as "every printed formula against the derivation at seeded random
states" are symbolic work whose result is a function of the source code, the
parameters and the package versions only.  :func:`cached_checks` stores their
records and errata rows as JSON in the project's verified cache
(:func:`analytic.held.store.cached`: integrity hash, atomic writes) under the
SHA-256 of a *key source* that contains

* the full text of every module of the packages named (the derivation, the
  print's transcription, the checks themselves), of :mod:`analytic.held` (the
  compiled integrators and the code printer a check may run) and of the
  records' judging,
* the ``repr`` of the parameters (exact: ``repr`` of a float round-trips),
* the bytes of the files named (an MJCF whose compiled geometry a check measures),
* the Python, NumPy, SciPy, SymPy, numba and MuJoCo versions,

so that an edit of any of them recomputes the checks: a stale result is never
served.  A record read back from the cache says so in its note, and is judged again
from its value and tolerance: the stored verdict is never used.  Records, errata
and the checks' ``data`` are stored as JSON; ``data`` may hold numbers, strings,
lists, tuples, string-keyed dicts and NumPy arrays (floats written with ``repr``:
read back bit for bit), and anything else is refused.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import json
import platform
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from .contract import Checks
from .records import INFORMATIONAL, CaseRecord, Erratum, Tolerance

#: appended, in parentheses with the computation's time, to the note of every record served
#: from the cache
CACHED_NOTE = "result cached on disk, keyed by the sources, parameters and versions"
_VERSIONS = ("numpy", "scipy", "sympy", "numba", "mujoco")


def key_source(label: str, packages: Iterable[str | Path], params=None,
               files: Iterable[str | Path] = ()) -> str:
    """Everything the checks depend on: the packages' module texts, ``repr(params)``, versions.

    Always added: :mod:`analytic.held` (the compiled integrators and the code generator,
    which a check may run) and the judging modules; ``files`` (an MJCF a check measures)
    enter by their bytes.
    """
    import analytic.held
    parts = [label, f"python {platform.python_version()}"]
    parts += [f"{name} {importlib.metadata.version(name)}" for name in _VERSIONS]
    parts.append(repr(params))
    for folder in (*packages, Path(analytic.held.__file__).parent):
        for path in sorted(Path(folder).glob("*.py")):
            parts += [str(path.name), path.read_text(encoding="utf-8")]
    here = Path(__file__).resolve().parent
    for name in ("checkcache.py", "records.py", "contract.py"):
        parts += [name, (here / name).read_text(encoding="utf-8")]
    for f in files:
        parts += [str(f), hashlib.sha256(Path(f).read_bytes()).hexdigest()]
    return "\n".join(parts)


def _encode(x):
    """``x`` as JSON values; arrays and tuples tagged so that :func:`_decode` restores them."""
    if isinstance(x, np.ndarray):
        if x.dtype.kind not in "biuf":
            raise ValueError(f"checks data: cannot cache an array of dtype {x.dtype}")
        return {"__ndarray__": x.ravel().tolist(), "dtype": x.dtype.str, "shape": list(x.shape)}
    if isinstance(x, tuple):
        return {"__tuple__": [_encode(v) for v in x]}
    if isinstance(x, list):
        return [_encode(v) for v in x]
    if isinstance(x, dict):
        if not all(isinstance(k, str) for k in x) or {"__ndarray__", "__tuple__"} & set(x):
            raise ValueError("checks data: dict keys must be strings (and not the encoder's tags)")
        return {k: _encode(v) for k, v in x.items()}
    if isinstance(x, np.generic):
        return _encode(x.item())
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    raise ValueError(f"checks data: cannot cache a {type(x).__name__}")


def _decode(x):
    if isinstance(x, list):
        return [_decode(v) for v in x]
    if isinstance(x, dict):
        if "__ndarray__" in x:
            return np.array(x["__ndarray__"], dtype=np.dtype(x["dtype"])).reshape(x["shape"])
        if "__tuple__" in x:
            return tuple(_decode(v) for v in x["__tuple__"])
        return {k: _decode(v) for k, v in x.items()}
    return x


def _dump(checks: Checks) -> str:
    return json.dumps({"records": [asdict(r) for r in checks.records],
                       "errata": [asdict(e) for e in checks.errata],
                       "data": _encode(dict(checks.data))}, indent=0)


def _judged_again(r: CaseRecord) -> CaseRecord:
    """A stored record judged again from its value and tolerance: a stored ``passed`` is never
    trusted (an edited file, or one a bug wrote, cannot produce a pass)."""
    passed = Tolerance(r.tolerance, r.note or INFORMATIONAL, r.bound).admits(r.value)
    return replace(r, value=float(r.value), passed=passed)


def _load(text: str, seconds: float) -> Checks:
    """The stored checks, each record judged again (:func:`_judged_again`); each record's time
    is this run's (``seconds``, the read), and its note keeps the time the computation took."""
    raw = json.loads(text)
    records = [_judged_again(CaseRecord(**r)) for r in raw["records"]]
    return Checks([replace(r, wall_s=seconds, note=f"{r.note} ({CACHED_NOTE}; computed in "
                                                   f"{r.wall_s:.2g} s)".strip()) for r in records],
                  [Erratum(**e) for e in raw["errata"]], _decode(raw.get("data", {})))


def cached_checks(tag: str, source: str, compute: Callable[[], Checks]) -> Checks:
    """``compute()``'s checks, from the cache when ``source`` (:func:`key_source`) is unchanged.

    The first run computes and stores them and returns them as computed; a later
    run with the same key source returns the stored ones, each record's note
    marked :data:`CACHED_NOTE` with the time the computation took, and its
    ``wall_s`` the time this run spent reading them (a report's time column is
    what the run cost).
    """
    from analytic.held.store import cached

    fresh: list[Checks] = []

    def build() -> str:
        fresh.append(compute())
        return _dump(fresh[0])

    start = time.perf_counter()
    entry = cached(source, build, tag=f"checks_{tag}", suffix=".json")
    if fresh:
        return fresh[0]
    try:
        return _load(entry.text, time.perf_counter() - start)
    except (ValueError, TypeError, KeyError, AttributeError):     # not a layout we wrote
        return compute()
