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
    """Add a system (a user's robot) to the registry; returns it.

    Names are unique: a name that is a bundled system's, an installed entry point's or
    another registered system's is refused (UsageError), so that no run can print one
    system's results under another's name. Registering the same object again is a no-op.
    Two systems may share a mechanism (a correct and a wrong model of one MJCF); their files
    are told apart by ``required_names`` (:func:`recognise`).
    """
    if not isinstance(system, System):
        raise TypeError(f"{system!r} is not a crossval System")
    name = system.name
    taken = _REGISTERED.get(name)
    if taken is system:
        return system
    what = ("a bundled system's" if name in _BUILTIN else
            "another registered system's" if taken is not None else
            "an installed system's (entry point)" if name in _entry_points() else None)
    if what is not None:
        raise UsageError(f"system name {name!r} is already {what}; give yours another name")
    _REGISTERED[name] = system
    return system


def load_file(path) -> None:
    """Import a user's Python file that registers systems (``crossval --systems FILE.py``).

    Its folder is put on ``sys.path`` first, so that the file can import its
    neighbours (the user's model module). A file already imported (by the same path) is
    not run again. Anything the file raises, a syntax error included, is a UsageError
    naming the file and the line (exit status 2), not a traceback.
    """
    import importlib.util
    import sys
    import traceback
    from pathlib import Path

    from crossval.core.errors import CrossvalError
    from crossval.core.modelfile import not_a_file

    path = Path(path).resolve()
    if (what := not_a_file(path)) is not None:
        raise UsageError(f"--systems {path}: {what}")
    known = sys.modules.get(path.stem)
    if known is not None and getattr(known, "__file__", None) and Path(known.__file__).resolve() == path:
        return
    if str(path.parent) not in sys.path:
        sys.path.insert(0, str(path.parent))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    mine = sys.modules.setdefault(path.stem, module) is module
    try:
        try:
            spec.loader.exec_module(module)
        except BaseException:
            if mine:
                sys.modules.pop(path.stem, None)
            raise
    except CrossvalError as exc:
        raise UsageError(f"--systems {path}: {exc}") from None
    except SyntaxError as exc:
        raise UsageError(f"--systems {path}: line {exc.lineno}: {type(exc).__name__}: "
                         f"{exc.msg}") from None
    except Exception as exc:                     # noqa: BLE001 - the user's file, named
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename) == path]
        where = f"line {frames[-1].lineno}: " if frames else ""
        raise UsageError(f"--systems {path}: {where}{type(exc).__name__}: {exc}") from None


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
        system = getattr(importlib.import_module(module), attr or "SYSTEM")
        if not isinstance(system, System):
            raise TypeError(f"entry point {name!r}: {system!r} is not a crossval System")
        _REGISTERED[name] = system
        return system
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
