"""``crossval new NAME --out DIR``: a runnable skeleton of a user's robot, from the shipped template.

The template (``crossval/templates/robot/*.tmpl``, shipped in the wheel) is a motor-driven
pendulum wired through the public API: its sympy model, its MJCF, the wiring, a pytest file
and a README of the steps.  ``NAME`` replaces the template's placeholder in file names and
texts; the skeleton runs untouched (``crossval --systems DIR/NAME_system.py run NAME`` exits
0, ``python -m pytest DIR`` passes).  Nothing existing is overwritten: ``DIR`` must be new or
empty.
"""
from __future__ import annotations

import keyword
from importlib.resources import files
from pathlib import Path

from .core.errors import UsageError

PLACEHOLDER = "{{name}}"


def _templates():
    return sorted((p for p in files("crossval").joinpath("templates", "robot").iterdir()
                   if p.name.endswith(".tmpl")), key=lambda p: p.name)


def check_name(name: str) -> None:
    from .systems import names
    if not name.isidentifier() or keyword.iskeyword(name) or not name.islower():
        raise UsageError(f"crossval new {name!r}: the name must be a lower-case Python "
                         "identifier (letters, digits, underscores), e.g. my_robot")
    if name in names():
        raise UsageError(f"crossval new {name!r}: {name} is already a system's name")


def new(name: str, out: Path) -> list[Path]:
    """Write the skeleton of robot ``name`` into ``out``; return the files written."""
    check_name(name)
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"crossval new: {out} exists and is not an empty folder (nothing is "
                         "overwritten: choose a new folder)")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for src in _templates():
        target = out / src.name[:-len(".tmpl")].replace("NAME", name)
        target.write_text(src.read_text(encoding="utf-8").replace(PLACEHOLDER, name),
                          encoding="utf-8")
        written.append(target)
    return written
