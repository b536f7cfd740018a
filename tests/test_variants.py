"""Every MJCF in models_xml/variants (and any --variants DIR) is recognised and cross-validated.

Each file is one test per scenario of its system, with that system's thresholds.  A file
the analytic model cannot represent is outside the analytic model, with the reason: its
verdict is asserted, never skipped.  A file that declares it is meant to be outside
(a header line ``EXPECTED: outside``) must be classified so, with every such case marked
expected in the report's cases; a file that does not declare it must not be outside (a
regression in the parameter reader cannot hide as a skip).
"""
from __future__ import annotations

import pytest

from crossval.core.errors import OutsideAnalyticModel
from crossval.core.harness import run
from crossval.systems import get_system, recognise
from crossval.variants import Outside, expected_outside, outcome, section, variant_plans

from conftest import MODELS, spec_set  # noqa: E402


_RUNS: dict = {}


def _run_file(path):
    """Every scenario of one file in one quick run on two processes (cached for its tests)."""
    if path not in _RUNS:
        system = get_system(recognise(path))      # raises for an unrecognised file
        try:
            _RUNS[path] = run(system, [path], quick=True, checks=True, jobs=2)
        except OutsideAnalyticModel as exc:
            _RUNS[path] = exc
    return _RUNS[path]


def test_variant_cross_validates(variant_file, scenario):
    meant = expected_outside(variant_file)
    result = _run_file(variant_file)
    if isinstance(result, OutsideAnalyticModel):
        assert meant, f"outside the analytic model, and the file does not declare it (EXPECTED: outside): {result}"
        # the report counts it: one case, verdict outside, marked expected, with the reason
        refused = Outside(get_system(recognise(variant_file)).name, result.message)
        (case,) = section([variant_file], [outcome(refused)], 0.0, 1)[0]
        assert (case.verdict, case.expected, case.premise) == ("outside", True, True)
        assert result.message in case.note and case.model == f"variants/{variant_file.name}"
        return
    records = [r for r in result.records if scenario is None or r.scenario == scenario
               or r.scenario not in result.scenarios]     # the scenario's and the checks'
    left = [r for r in records if r.verdict == "outside"]
    if meant:
        assert left, "declared outside the analytic model (EXPECTED: outside), but it was cross-validated"
        return
    assert not left, "\n".join(f"outside: {r.candidate} {r.metric} = {r.value:.3e} ({r.note})" for r in left)
    failed = [f"{r.candidate} vs {r.reference}: {r.metric} = {r.value:.3e} (tolerance {r.tolerance})"
              for r in records if not r.passed]
    assert records and not failed, "\n".join(failed)


def test_shipped_outside_variant_is_counted_as_expected():
    """The report's variants: the refused file has its case, outside and expected; the others none."""
    planned = [(f, e) for f, e in variant_plans() if f.name == "offset_pendulum.xml"]
    assert len(planned) == 1 and expected_outside(planned[0][0])
    cases, prose, _ = section([planned[0][0]], [outcome(planned[0][1])], 0.0, 1)
    assert [(c.scenario, c.verdict, c.expected) for c in cases] == [("load", "outside", True)]
    assert "outside the analytic model, as expected" in prose
    assert not any(expected_outside(f) for f in (MODELS / "variants").glob("*.xml") if f != planned[0][0])


def test_outside_variant_is_recognised_and_named():
    path = MODELS / "variants" / "offset_pendulum.xml"
    system = get_system(recognise(path))
    with pytest.raises(OutsideAnalyticModel, match="straight below"):
        run(system, [path], ["open_loop"], quick=True, checks=False)


def test_unrecognised_file_names_what_is_missing(edited):
    bad = edited(MODELS / "shell_pendulum.xml", spec_set("body", "pendulum", "name", "bob"))
    from crossval.core.errors import ModelError
    with pytest.raises(ModelError, match="closest is shell_pendulum, which needs body 'pendulum'"):
        recognise(bad)
