"""The bad-input catalogue's fixtures: ``cli`` (the CLI in this process, its simulations
counted) and the reset of ``--allow-outside-files``'s environment variable (:mod:`catalogue`)."""
from __future__ import annotations

import pytest

import crossval.core.harness
import crossval.sweep
from crossval.core.mjcf import ALLOW_OUTSIDE

from .catalogue import Result, call


@pytest.fixture(autouse=True)
def _outside_files_env(monkeypatch):
    """``--allow-outside-files`` sets an environment variable for the workers: undo it."""
    monkeypatch.setenv(ALLOW_OUTSIDE, "0")


@pytest.fixture
def cli(monkeypatch, capfd):
    """``cli(*args)``: :func:`call` with the simulations counted and MuJoCo's own prints kept."""
    spy: list = []
    for owner, name in ((crossval.core.harness, "execute"), (crossval.sweep, "_execute")):
        real = getattr(owner, name)
        monkeypatch.setattr(owner, name, lambda *a, _real=real, **k: spy.append(1) or _real(*a, **k))

    def run(*args) -> Result:
        capfd.readouterr()
        r = call(args, spy)
        spy.clear()
        printed = capfd.readouterr().err            # written to fd 2 by C code (MuJoCo)
        return Result(r.code, r.out, r.err + printed, r.wall_s, r.simulated)

    return run
