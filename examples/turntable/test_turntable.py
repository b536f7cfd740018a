"""The turntable's own tests, as a user writes them: the project's pytest plugin and helpers.

Run from the repository root (``make test`` does)::

    .venv/bin/python -m pytest examples/turntable --crossval-variants examples/turntable/variants
"""
from __future__ import annotations

import numpy as np

from crossval.api import assert_agrees, assert_equations_agree, check_conformance, run

import turntable_system as ts


def test_mujoco_agrees_with_the_kane_model():
    result = assert_agrees(ts.SYSTEM, jobs=2)          # fails with the agreement table
    rec = next(r for r in result.records if r.metric == "centre_xy_max_abs_m")
    assert 0 < rec.value < 1e-4


def test_the_equations_are_mujocos():
    """The Kane model's equations against MuJoCo's at 1,000 states, through the map's closed-form
    derivatives (``map_jacobian``, ``map_drift``): every equation to 1e-12 of its terms (rounding,
    no difference bound), the closed forms equal to the map's own differences, and the rolling
    contact sees no slip at the model's velocities."""
    report = assert_equations_agree(ts.SYSTEM, jobs=2)   # fails with the equations table
    for r in report.records:
        assert not r.flagged, r.text
        if r.kind == "dynamics":
            assert r.tolerance == 1e-12 and r.bound == 0.0 and r.value <= 1e-12
    constraints = next(r for r in report.records if r.equation == "constraints")
    assert constraints.value <= 1e-12
    state_map = next(r for r in report.records if r.equation == "state map")
    assert "closed-form J'u matches the map's differences" in [t.name for t in state_map.terms]


def test_the_equations_without_closed_forms():
    """With no closed form the check differences ``to_mujoco`` itself (what a user gets with no
    line more): nothing flagged, each tolerance raised only by the stated difference bound."""
    from dataclasses import replace
    system = replace(ts.SYSTEM, state_map_jacobian=None, state_map_drift=None,
                     to_mujoco_many=None, state_map_jacobian_many=None,
                     state_map_drift_many=None)
    report = assert_equations_agree(system, states=200, along=10, jobs=1)
    for r in report.records:
        if r.kind == "dynamics":
            assert 0.0 < r.bound and r.tolerance == max(1e-12, 10 * r.bound) <= 1e-10


def test_the_derivation_meets_its_closed_form():
    """The centre circles a fixed point at Omega k/(1+k) = 2/7 Omega for a solid ball."""
    params = ts.SYSTEM.load(ts.SYSTEM.mjcf)
    m, r, i_c = params
    assert np.isclose(i_c / (m * r**2), 0.4)            # the MJCF describes a uniform solid ball
    records = ts.closed_form(ts.SYSTEM, params)
    assert all(rec.passed for rec in records), records


def test_a_sliding_ball_is_outside_the_model_not_a_disagreement(tmp_path):
    """With almost no friction the ball slides: the premise fails, the verdict is 'outside'."""
    import mujoco
    spec = mujoco.MjSpec.from_file(str(ts.SYSTEM.mjcf))
    for g in ("table_top", "ball_geom"):
        spec.geom(g).friction = [1e-4, 0.0, 0.0]
    path = tmp_path / "slippery.xml"
    path.write_text(spec.to_xml())
    result = run(ts.SYSTEM, [path], checks=False)
    assert result.outside and {r.metric for r in result.outside} & {"slip_speed_max_m_s",
                                                                     "friction_use_max"}


def test_conformance():
    check_conformance(ts.SYSTEM)


def test_variants(crossval_variant):
    """Every MJCF of --crossval-variants DIR cross-validates (the project's pytest plugin)."""
    crossval_variant.assert_agrees()


def test_the_many_state_maps_are_the_one_state_maps_and_a_wrong_one_is_named():
    """turntable_many.py's maps over arrays, compared by the check with the one-state maps: equal
    to rounding; one with a 1e-6 error in its drift is named by its own term of the "state map"
    record (the equations it then corrupts fail too), the other forms are not; a derivative's
    many-state form without its one-state form is refused."""
    from dataclasses import replace

    import pytest

    import turntable_many
    report = assert_equations_agree(ts.SYSTEM, states=100, along=5)
    terms = {t.name: t for t in next(r for r in report.records if r.equation == "state map").terms}
    for name in ("put_many matches put", "jacobian_many matches jacobian",
                 "drift_many matches drift", "rhs_many matches rhs",
                 "mass_matrix_many matches mass_matrix"):
        assert terms[name].value <= 1e-13 and not terms[name].flagged, name

    def off(*args):
        return turntable_many.map_drift_many(*args) * (1.0 + 1e-6)
    with pytest.raises(AssertionError) as failed:
        assert_equations_agree(replace(ts.SYSTEM, state_map_drift_many=off), states=100, along=5)
    assert "drift_many differs from its one-state form" in str(failed.value)
    assert "put_many differs" not in str(failed.value)
    assert "jacobian_many differs" not in str(failed.value)
    with pytest.raises(ValueError, match="state_map_jacobian_many without state_map_jacobian"):
        replace(ts.SYSTEM, state_map_jacobian=None)


def test_a_many_state_map_of_the_wrong_shape_is_named():
    """A ``to_mujoco_many`` field of the wrong shape: a one-line error naming the field."""
    from dataclasses import replace

    import pytest

    from crossval.api import ModelError

    def short(*args):
        fields = ts.SYSTEM.to_mujoco_many(*args)
        return {**fields, "qvel": fields["qvel"][:, :-1]}
    with pytest.raises(ModelError, match=r"to_mujoco_many returned qvel of shape \(\d+, 6\)"):
        assert_equations_agree(replace(ts.SYSTEM, to_mujoco_many=short), states=20, along=2)
