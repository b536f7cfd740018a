"""What the Sphericle's test files share: the bundled model and its text, the parameters
fixture (``SYSTEM.load``) and the parameter tuple of the derivation."""
from __future__ import annotations

import pytest

from analytic.sphericle import derivation as D
from analytic.sphericle.params import Params
from crossval.core.resources import model_path
from crossval.systems.sphericle import SYSTEM, sides

DEFAULT_MODEL = model_path("sphericle.xml")
XML = DEFAULT_MODEL.read_text()
RICHARDSON = sides.RICHARDSON


@pytest.fixture(scope="module")
def params() -> Params:
    return SYSTEM.load(DEFAULT_MODEL)


def ptuple(p: Params):
    v = p.symbol_values()
    return tuple(v[k] for k in D.PARAM_NAMES)
