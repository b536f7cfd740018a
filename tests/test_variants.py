"""Every MJCF in models_xml/variants (and any --variants DIR) is recognised and cross-validated.

Each file is one test per scenario of its system, with that system's
thresholds.  A file the analytic model cannot represent is reported as
outside the analytic model, with the reason, as a skip: it is neither a
disagreement nor a pass.
"""
from __future__ import annotations

import pytest

from crossval.errors import OutsideAnalyticModel
from crossval.systems import get_system, recognise, run_quick


def test_variant_cross_validates(variant_file, scenario):
    system = get_system(recognise(variant_file))      # raises for an unrecognised file
    try:
        records = run_quick(system, variant_file, scenario)
    except OutsideAnalyticModel as exc:
        pytest.skip(f"outside the analytic model: {exc}")
    failed = [f"{r.candidate} vs {r.reference}: {r.metric} = {r.value:.3e} (tolerance {r.tolerance})"
              for r in records if not r.passed]
    assert records and not failed, "\n".join(failed)


def test_outside_variant_is_recognised_and_named():
    from conftest import MODELS
    path = MODELS / "variants" / "offset_pendulum.xml"
    system = get_system(recognise(path))
    with pytest.raises(OutsideAnalyticModel, match="straight below"):
        system.run(path, "open_loop", quick=True)


def test_unrecognised_file_names_what_is_missing(variant):
    from conftest import MODELS
    bad = variant(MODELS / "shell_pendulum.xml", ('<body name="pendulum">', '<body name="bob">'))
    from crossval.errors import ModelError
    with pytest.raises(ModelError, match="closest is shell_pendulum, which needs body 'pendulum'"):
        recognise(bad)
