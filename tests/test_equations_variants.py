"""Every shipped parameter variant's equations agree with MuJoCo's (the equation-level check).

A variant changes the numbers, not the mechanism: every correct model's equations must still
be MuJoCo's, and every deliberately wrong one's defect still named, with the variant's own
parameters (read from its file).  A file outside the analytic model is not checked here (its
verdict is tested in ``test_variants.py``).
"""
from __future__ import annotations

import pytest

from crossval.core.errors import OutsideAnalyticModel
from crossval.systems import get_system, recognise
from crossval.testing import assert_equations_agree

from conftest import MODELS  # noqa: E402

FILES = sorted((MODELS / "variants").glob("*.xml"))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_variant_equations_agree(path):
    system = get_system(recognise(path))
    try:
        system.load(path)
    except OutsideAnalyticModel:
        assert "OUTSIDE the analytic model" in path.read_text()
        return
    report = assert_equations_agree(system, path, states=100, along=0)
    assert all(not t.flagged for r in report.records if not r.expected_defect for t in r.terms)
