"""A system's scenario-independent checks cached on disk, keyed by everything they depend on.

Checks such as "every printed formula against the derivation at seeded random
states" are symbolic work whose result is a function of the source code, the
parameters and the package versions only.  :func:`cached_checks` stores their
records and errata rows as JSON in the project's verified cache
(:func:`analytic.held.store.cached`: integrity hash, atomic writes) under the
SHA-256 of a *key source* that contains

* the full text of every module of the packages named (the derivation, the
  print's transcription, the checks themselves, the records' judging),
* the ``repr`` of the parameters (exact: ``repr`` of a float round-trips),
* the Python, NumPy, SciPy, SymPy and MuJoCo versions,

so that an edit of any of them recomputes the checks: a stale result is never
served.  A record read back from the cache says so in its note.  Only records
and errata are cached; checks that carry ``data`` (arrays for figures) are not.
"""
from __future__ import annotations

import importlib.metadata
import json
import platform
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Callable, Iterable

from .contract import Checks
from .records import CaseRecord, Erratum

#: appended, in parentheses with the computation's time, to the note of every record served
#: from the cache
CACHED_NOTE = "result cached on disk, keyed by the sources, parameters and versions"
_VERSIONS = ("numpy", "scipy", "sympy", "mujoco")


def key_source(label: str, packages: Iterable[str | Path], params=None) -> str:
    """Everything the checks depend on: the packages' module texts, ``repr(params)``, versions."""
    parts = [label, f"python {platform.python_version()}"]
    parts += [f"{name} {importlib.metadata.version(name)}" for name in _VERSIONS]
    parts.append(repr(params))
    for folder in packages:
        for path in sorted(Path(folder).glob("*.py")):
            parts += [str(path.name), path.read_text(encoding="utf-8")]
    here = Path(__file__).resolve().parent
    for name in ("checkcache.py", "records.py", "contract.py"):
        parts += [name, (here / name).read_text(encoding="utf-8")]
    return "\n".join(parts)


def _dump(checks: Checks) -> str:
    if checks.data:
        raise ValueError("checks with data cannot be cached")
    return json.dumps({"records": [asdict(r) for r in checks.records],
                       "errata": [asdict(e) for e in checks.errata]}, indent=0)


def _load(text: str, seconds: float) -> Checks:
    """The stored checks; each record's time is this run's (``seconds``, the read), and its
    note keeps the time the computation took."""
    raw = json.loads(text)
    records = [CaseRecord(**r) for r in raw["records"]]
    return Checks([replace(r, wall_s=seconds, note=f"{r.note} ({CACHED_NOTE}; computed in "
                                                   f"{r.wall_s:.2g} s)".strip()) for r in records],
                  [Erratum(**e) for e in raw["errata"]])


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
    return fresh[0] if fresh else _load(entry.text, time.perf_counter() - start)
