"""The registry: every system the harness knows, as :class:`~crossval.core.contract.System` objects.

Built-in systems live in this package, one folder each with the same file
names.  A user's system is added with :func:`register` (or through the
``crossval.systems`` entry-point group of an installed package, whose value
is ``module:attribute`` naming a System instance).
"""
from __future__ import annotations

import importlib
from importlib.metadata import entry_points

from crossval.core.contract import System
from crossval.core.errors import ModelError, UsageError

_BUILTIN = {
    "shell_pendulum": "crossval.systems.shell_pendulum",
    "sphericle": "crossval.systems.sphericle",
    "butterfly": "crossval.systems.butterfly",
}
_REGISTERED: dict[str, System] = {}


def register(system: System) -> System:
    """Add a system (a user's robot) to the registry; returns it."""
    if not isinstance(system, System):
        raise TypeError(f"{system!r} is not a crossval System")
    _REGISTERED[system.name] = system
    return system


def load_file(path) -> None:
    """Import a user's Python file that registers systems (``crossval --systems FILE.py``).

    Its folder is put on ``sys.path`` first, so that the file can import its
    neighbours (the user's model module).
    """
    import importlib.util
    import sys
    from pathlib import Path

    path = Path(path).resolve()
    if not path.is_file():
        raise UsageError(f"--systems {path}: " + ("is a directory" if path.is_dir() else "file not found"))
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(path.stem, module)
    spec.loader.exec_module(module)


def _entry_points() -> dict[str, str]:
    return {ep.name: ep.value for ep in entry_points(group="crossval.systems")}


def names() -> list[str]:
    """Every known system name: built-in, installed through entry points, registered."""
    return list(dict.fromkeys([*_BUILTIN, *_entry_points(), *_REGISTERED]))


def get_system(name: str) -> System:
    """The System object called ``name``; UsageError listing the known names otherwise."""
    if name in _REGISTERED:
        return _REGISTERED[name]
    if name in _BUILTIN:
        return importlib.import_module(_BUILTIN[name]).SYSTEM
    eps = _entry_points()
    if name in eps:
        module, _, attr = eps[name].partition(":")
        return register(getattr(importlib.import_module(module), attr or "SYSTEM"))
    raise UsageError(f"unknown system {name!r}; known: {', '.join(names())}")


#: the kinds of named MJCF elements a system's ``required_names`` may list
NAMED_KINDS = ("body", "actuator", "joint", "geom", "site", "sensor", "equality", "tendon",
               "text", "numeric")


def required_set(system: System) -> frozenset:
    """A system's required names as a set of ``(kind, name)``."""
    return frozenset((k, n) for k, ns in system.required_names.items() for n in ns)


def recognise(path) -> str:
    """The system an MJCF file belongs to, from the names each system requires.

    Of the systems whose required names the file has, the one whose requirements include
    all the others' is chosen (two systems on one mechanism: the one that requires a name
    more); raises :class:`~crossval.core.errors.ModelError` naming the file when no system
    matches, or several with none more specific.
    """
    import mujoco

    from crossval.core.mjcf import load_model

    model = load_model(path)
    objs = {k: getattr(mujoco.mjtObj, f"mjOBJ_{k.upper()}") for k in NAMED_KINDS}
    hits, closest = [], []
    for name in names():
        req = get_system(name).required_names
        unknown = [k for k in req if k not in objs]
        if unknown:
            raise UsageError(f"system {name}: required_names kind {unknown[0]!r} is not one of "
                             f"{', '.join(NAMED_KINDS)}")
        missing = [f"{k} '{n}'" for k, ns in req.items() for n in ns
                   if mujoco.mj_name2id(model, objs[k], n) < 0]
        (closest if missing else hits).append((name, missing))
    if len(hits) == 1:
        return hits[0][0]
    if not hits:
        near = min(closest, key=lambda c: len(c[1]))
        raise ModelError(path, "not recognised as any system; closest is "
                         f"{near[0]}, which needs {', '.join(near[1])}")
    sets = {h[0]: required_set(get_system(h[0])) for h in hits}
    widest = [n for n, s in sets.items() if all(s >= other for other in sets.values())]
    if len(widest) == 1:
        return widest[0]
    raise ModelError(path, f"matches several systems: {[h[0] for h in hits]} (none requires a "
                     "name the others do not: give one of them required_names)")
