"""The equation check's many-state forms (``rhs_many``, ``mass_matrix_many``, ``put_many``): a
speed-up that must not change a record, and that is itself checked against the one-state forms."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from crossval.core.equations import check_equations
from crossval.core.equations.many import MANY_FORMS
from crossval.core.equations.probe import TwinProbe, distinct
from crossval.core.harness import load
from crossval.systems import get_system


class _Edited:
    """A system whose equation models are edited by ``edit(model) -> model``."""

    def __init__(self, system, edit):
        self._system, self._edit = system, edit

    def __getattr__(self, name):
        return getattr(self._system, name)

    def equations(self, params, mjcfs, references):
        spec = self._system.equations(params, mjcfs, references)
        return replace(spec, models=tuple(self._edit(m) for m in spec.models))


def _one_state_forms(model):
    return replace(model, rhs_many=None, mass_matrix_many=None, with_speeds_many=None,
                   draw_many=None,
                   twins=tuple(replace(t, put_many=None, jacobian_many=None, drift_many=None)
                               for t in model.twins))


def _records(system, states=120, name="shell_pendulum"):
    paths, params = load(get_system(name))
    report = check_equations(system, params, paths, states=states, along=5, jobs=1)
    return {(r.model, r.twin, r.equation): r for r in report.records}


@pytest.fixture(scope="module")
def shell():
    return _records(get_system("shell_pendulum"))


def test_the_shells_many_state_forms_change_no_dynamics_record(shell):
    """The shell's ``rhs_many`` and ``put_many`` against ``rhs`` and ``put`` state by state: every
    dynamics record is the same, bit for bit; the map records gain the two comparisons, at 0."""
    plain = _records(_Edited(get_system("shell_pendulum"), _one_state_forms))
    assert plain.keys() == shell.keys()
    for key, r in shell.items():
        p = plain[key]
        if r.kind == "dynamics":
            assert (r.value, r.relative, r.passed) == (p.value, p.relative, p.passed), key
            assert [(t.name, t.value) for t in r.terms] == [(t.name, t.value) for t in p.terms]
        elif r.equation == "state map":
            names = {t.name: t for t in r.terms}
            # numpy's elementary functions against the C library's: equal to rounding
            assert names[MANY_FORMS["rhs"]].value <= 1e-14
            assert names[MANY_FORMS["put"]].value <= 1e-14
            assert MANY_FORMS["put"] not in {t.name for t in p.terms}
            assert r.passed


def _planted_put(model):
    def put_many(m, T, X, TAU, many=model.twins[0].put_many):
        got = many(m, T, X, TAU)
        got["qvel"] = got["qvel"] + 1e-6
        return got
    twin = model.twins[0]
    return replace(model, twins=(replace(twin, put_many=put_many),) + model.twins[1:])


def _planted_rhs(model):
    def rhs_many(T, X, TAU, many=model.rhs_many):
        out = many(T, X, TAU)
        out[:, 2] += 1e-3
        return out
    return replace(model, rhs_many=rhs_many)


def _planted_twin(field):
    """The twin's many-state form ``field`` (made from the one-state form row by row where the
    twin has none) off by 1e-6."""
    def plant(model):
        twin = model.twins[0]
        one = getattr(twin, field.replace("_many", ""))
        base = getattr(twin, field) or (lambda *rows: np.array([one(*r) for r in zip(*rows)]))

        def many(*args):
            return np.asarray(base(*args)) + 1e-6
        return replace(model, twins=(replace(twin, **{field: many}),) + model.twins[1:])
    return plant


def _planted_mass(scale):
    def plant(model):
        def many(T, X, TAU, one=model.mass_matrix_many):
            return one(T, X, TAU) * (1.0 + scale)
        return replace(model, mass_matrix_many=many)
    return plant


def _planted_rhs_at_rest(model):
    """Wrong only where both speeds are zero: at the structured states, never at a sample."""
    def rhs_many(T, X, TAU, many=model.rhs_many):
        out = many(T, X, TAU)
        out[np.all(X[:, 2:4] == 0.0, axis=1), 2] += 1e-3
        return out
    return replace(model, rhs_many=rhs_many)


@pytest.mark.parametrize("name, plant, form, model", [
    ("shell_pendulum", _planted_put, "put", "analytic_C"),
    ("shell_pendulum", _planted_rhs, "rhs", "analytic_C"),
    ("shell_pendulum", _planted_rhs_at_rest, "rhs", "analytic_C"),
    ("shell_pendulum", _planted_mass(1e-6), "mass", "analytic_C"),
    ("butterfly", _planted_mass(3e-8), "mass", "model1"),
    ("sphericle", _planted_twin("jacobian_many"), "jacobian", "analytic:dynamic"),
    ("sphericle", _planted_twin("drift_many"), "drift", "analytic:dynamic"),
    ("butterfly", lambda m: replace(m, with_speeds_many=lambda X, U, one=m.with_speeds_many:
                                    one(X, U) + 1e-9) if m.with_speeds_many else m,
     "speeds", "model2")])
def test_a_many_state_form_that_differs_fails_the_map_record_under_its_name(name, plant, form,
                                                                           model):
    """A many-state form off by a little, anywhere the evaluation uses it (here also where it is
    wrong only at the structured states, or by 3e-8 of a butterfly's 1.6e-3 kg m^2), fails the
    "state map" record under its own name."""
    records = _records(_Edited(get_system(name), plant), states=40, name=name)
    twin = next(k[1] for k in records if k[0] == model)
    r = records[(model, twin, "state map")]
    flagged = {t.name: t for t in r.terms if t.flagged}
    assert MANY_FORMS[form] in flagged and not r.passed, r.text
    assert flagged[MANY_FORMS[form]].relative > 1e-9


def test_a_put_many_of_the_wrong_shape_or_field_is_refused():
    system = get_system("shell_pendulum")
    paths, params = load(system)
    model = system.equations(params, paths, {}).models[0]
    twin = model.twins[0]
    T, X, TAU = np.zeros(3), np.zeros((3, 4)), np.zeros((3, 1))
    bad = replace(twin, put_many=lambda m, T, X, TAU: {"qpos": np.zeros((2, m.nq))})
    with pytest.raises(ValueError, match="put_many's qpos has shape"):
        TwinProbe(model, bad).mapped(T, X, TAU)
    bad = replace(twin, put_many=lambda m, T, X, TAU: {"qacc": np.zeros((3, m.nv))})
    with pytest.raises(ValueError, match=r"fields \['qacc'\]"):
        TwinProbe(model, bad).mapped(T, X, TAU)


def test_distinct_rows_keep_their_first_order_and_tell_signed_zeros_apart():
    group = np.repeat(np.arange(3), 4)
    tau = np.array([[1.0], [0.0], [1.0], [0.0], [2.0], [2.0], [0.0], [-0.0], [5.0], [5.0],
                    [5.0], [5.0]])
    first, inverse = distinct(group, tau)
    assert first.tolist() == [0, 1, 4, 6, 7, 8]
    assert inverse.tolist() == [0, 1, 0, 1, 2, 2, 3, 4, 5, 5, 5, 5]


@pytest.mark.parametrize("fault, message", [("first", "draw_many does not give draw's states"),
                                            ("short", "draw_many gave 9 states, not 10")])
def test_a_draw_many_that_differs_from_draw_is_refused(fault, message):
    def plant(model):
        def many(rng, n, one=model.draw_many):
            out = one(rng, n)
            if fault == "short":
                return out[:-1]
            return [out[0]._replace(x=out[0].x + 1e-12)] + out[1:]
        return replace(model, draw_many=many)
    with pytest.raises(ValueError, match=message):
        _records(_Edited(get_system("shell_pendulum"), plant), states=10)


@pytest.mark.parametrize("name", ["shell_pendulum", "butterfly"])
def test_the_bundled_draw_many_gives_draws_states_bit_for_bit(name):
    system = get_system(name)
    paths, params = load(system)
    models = system.equations(params, paths, {}).models
    assert all(m.draw_many is not None for m in models)
    for model in models[:6]:
        many = model.draw_many(np.random.default_rng(11), 1000)
        rng = np.random.default_rng(11)
        for s in many:
            d = model.draw(rng)
            assert s.x.tobytes() == d.x.tobytes() and s.tau.tobytes() == d.tau.tobytes()
            assert s.t == d.t


def test_a_many_state_form_without_its_one_state_form_is_refused():
    system = get_system("butterfly")
    paths, params = load(system)
    model = system.equations(params, paths, {}).models[2]
    with pytest.raises(ValueError, match="with_speeds_many without with_speeds"):
        replace(model, with_speeds=None)
    with pytest.raises(ValueError, match="mass_matrix_many without mass_matrix"):
        replace(model, mass_matrix=None)


def test_the_reference_runs_go_beside_the_evaluation_only_where_the_models_do_not_read_them():
    """With two processes the shell's reference runs are a job of the pool (its models' box
    does not come from them), and the records are those of one process, bit for bit."""
    system = get_system("shell_pendulum")
    paths, params = load(system)
    one = check_equations(system, params, paths, states=30, along=4, jobs=1)
    two = check_equations(system, params, paths, states=30, along=4, jobs=2)
    assert "references beside" in two.stages_s and "references beside" not in one.stages_s
    a, b = one.to_json(), two.to_json()
    for r in a["records"] + b["records"]:
        r.pop("wall_s")
    assert a["records"] == b["records"]
    assert system.equations_use_references is False

    class Reads(_Edited):
        equations_use_references = True
    reads = check_equations(Reads(system, lambda m: m), params, paths, states=10, along=2,
                            jobs=2)
    assert "references beside" not in reads.stages_s
