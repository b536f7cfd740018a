"""pytest plugin: ``--crossval-variants DIR`` cross-validates every MJCF file in DIR.

Registered through the ``pytest11`` entry point, so it works in any repository
where this package is installed.  A test that takes the ``crossval_variant``
argument is run once per file of the given folders (each recognised by its
system's required names) and scenario::

    def test_my_variants(crossval_variant):
        crossval_variant.assert_agrees()
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest


def pytest_addoption(parser):
    group = parser.getgroup("crossval", "cross-validation of analytic models against MuJoCo")
    group.addoption("--crossval-variants", action="append", default=[], metavar="DIR",
                    help="cross-validate every *.xml in DIR (repeatable) in tests that take "
                         "the crossval_variant argument")


@dataclass(frozen=True)
class VariantCase:
    """One MJCF file and one scenario of the system that recognises it."""

    path: Path
    scenario: str | None

    #: the equation-level check runs with the file's first scenario (once per file)
    first: bool = True

    def assert_agrees(self, quick: bool = True, states: int = 200):
        """The file's scenario agrees; with its first scenario, its equations agree too
        (:func:`crossval.testing.assert_equations_agree`, ``states`` random states)."""
        from crossval.systems import get_system, recognise
        from crossval.testing import assert_agrees, assert_equations_agree
        system = get_system(recognise(self.path))
        result = assert_agrees(system, [self.scenario] if self.scenario else None,
                               model=self.path, quick=quick)
        if self.first:
            assert_equations_agree(system, self.path, states=states, along=10)
        return result


def pytest_generate_tests(metafunc):
    if "crossval_variant" not in metafunc.fixturenames:
        return
    folders = [Path(d) for d in metafunc.config.getoption("crossval_variants")]
    for d in folders:
        if not d.is_dir():
            raise pytest.UsageError(f"--crossval-variants {d}: not a folder")
    from crossval.core.errors import CrossvalError
    from crossval.systems import get_system, recognise
    cases, ids = [], []
    for f in sorted({p.resolve() for d in folders for p in d.glob("*.xml")}):
        try:
            system = get_system(recognise(f))
            scenarios = list(system.scenarios(system.load(f), quick=True))
        except CrossvalError:
            scenarios = [None]      # the test reports the recognition or model error
        for k, sc in enumerate(scenarios):
            cases.append(VariantCase(f, sc, k == 0))
            ids.append(f"{f.stem}-{sc}")
    metafunc.parametrize("crossval_variant", cases, ids=ids)
