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
}


def get_system(name: str) -> ModuleType:
    if name not in SYSTEM_MODULES:
        raise KeyError(f"unknown system {name!r}; known: {', '.join(SYSTEM_MODULES)}")
    return importlib.import_module(SYSTEM_MODULES[name])
