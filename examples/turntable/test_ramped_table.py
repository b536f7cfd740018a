"""The spinning-up table: a moving constraint fed its rate from the law itself.

``input_rates="supplied"``: the model's ``dOmega/dt`` is the ramp's slope, computed from the
same law that drives the table's servo; it agrees with MuJoCo within its reasoned tolerance.
The same derivation with ``input_rates="held"`` (dOmega/dt = 0 between samples) never feels
the spin-up and is far off: "held" is wrong for a constraint that moves at a changing rate.
"""
from __future__ import annotations

from dataclasses import replace
from functools import partial

from crossval.api import MechanicsModel, assert_agrees, assert_equations_agree, register, run

import ramped_table_system as rt


def test_the_spin_up_agrees_with_its_rate_fed_from_the_law():
    result = assert_agrees(rt.SYSTEM, jobs=2)
    rec = next(r for r in result.records if r.metric == "centre_xy_max_abs_m")
    assert rec.value < rt.AIM.limit
    rates = result.scenarios["spin_up"].runs["analytic"].inputs["dOmega/dt"]
    assert rates[:100].min() == rates[:100].max() == rt.SPIN_UP.slope     # the ramp's slope


def test_held_rates_miss_the_spin_up():
    held = MechanicsModel.cached(partial(rt._derive, "held"), sources=[rt.HERE / "turntable_model.py"],
                                 name="turntable_held")
    system = register(replace(rt.SYSTEM, name="ramped_table_held", model=held,
                              to_mujoco=rt.base.to_mujoco))
    rec = next(r for r in run(system, jobs=2, checks=False).records
               if r.metric == "centre_xy_max_abs_m")
    assert rec.value > 100 * rt.AIM.limit, rec.value


def test_the_equations_are_mujocos_on_the_moving_table():
    """The rate-fed model's equations against MuJoCo's: the table's angular acceleration enters
    through the map's drift (the inputs' own rates); nothing flagged, the many-state map the
    one-state map's."""
    report = assert_equations_agree(rt.SYSTEM, states=200, along=10)
    for r in report.records:
        assert not r.flagged, r.text
