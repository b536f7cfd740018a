"""Registry of the systems the harness knows.

Each system is a module exposing ``NAME``, ``DEFAULT_MODEL``, ``SCENARIOS``,
``REQUIRED_NAMES`` (for recognising a user's MJCF), ``run(model_path=None,
scenario=None)`` and ``report(out_dir, model_path=None)``.
"""
from __future__ import annotations

import importlib
from types import ModuleType

SYSTEM_MODULES = {
    "shell_pendulum": "crossval.systems.shell_pendulum",
    "sphericle": "crossval.systems.sphericle",
    "butterfly": "crossval.systems.butterfly",
}


def get_system(name: str) -> ModuleType:
    if name not in SYSTEM_MODULES:
        raise KeyError(f"unknown system {name!r}; known: {', '.join(SYSTEM_MODULES)}")
    return importlib.import_module(SYSTEM_MODULES[name])


def recognise(path) -> str:
    """The system an MJCF file belongs to, from its required body and actuator names.

    Raises :class:`~crossval.errors.ModelError` naming the file when no system,
    or more than one, matches.
    """
    import mujoco

    from crossval.errors import ModelError
    from crossval.mjcf import load_model

    model = load_model(path)
    objs = {"body": mujoco.mjtObj.mjOBJ_BODY, "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR}
    hits, closest = [], []
    for name in SYSTEM_MODULES:
        req = get_system(name).REQUIRED_NAMES
        missing = [f"{k} '{n}'" for k, names in req.items() for n in names
                   if mujoco.mj_name2id(model, objs[k], n) < 0]
        (closest if missing else hits).append((name, missing))
    if len(hits) == 1:
        return hits[0][0]
    if not hits:
        near = min(closest, key=lambda c: len(c[1]))
        raise ModelError(path, "not recognised as any system; closest is "
                         f"{near[0]}, which needs {', '.join(near[1])}")
    raise ModelError(path, f"matches several systems: {[h[0] for h in hits]}")


def run_quick(system: ModuleType, path, scenario):
    """``system.run(path, scenario)``, in its quick mode where the system has one."""
    import inspect

    if "quick" in inspect.signature(system.run).parameters:
        return system.run(path, scenario, quick=True)
    return system.run(path, scenario)


def validator(system: ModuleType):
    """The system's ``validate_model(model, label)``, or a check that it has the required names."""
    if hasattr(system, "validate_model"):
        return system.validate_model

    def validate(model, label):
        from crossval.mjcf import require
        require(model, label, **system.REQUIRED_NAMES)

    return validate
