"""The equation-level check: correct models name nothing, wrong ones are named exactly.

Every bundled system is checked at 1,000 seeded random states per model (plus states along
each scenario's reference run; the turntable, a user's model, in its own tests,
``examples/turntable``); the deliberately wrong models they ship (the excess reaction
torque, the print's N and M-bar, the outline rolling rule) must be named with the right
equation, kind and coefficient; a user's cart-pole brought through the public API, with five
plausible mistakes, must have each named.
"""
from __future__ import annotations

import json
import subprocess
import sys
from functools import partial
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crossval.core.equations import check_equations, stencil
from crossval.core.equations.probe import TwinProbe
from crossval.core.harness import load
from crossval.systems import get_system

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cart_pole  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RELATIVE = 1e-12          # the targets: every equation of a correct model, and every constraint
KINEMATIC = 1e-12


def _check(system, states=1000, along=50, jobs=2, **kw):
    paths, params = load(system)
    return check_equations(system, params, paths, states=states, along=along, jobs=jobs, **kw)


@pytest.fixture(scope="module", params=["shell_pendulum", "sphericle", "butterfly"])
def bundled(request):
    return _check(get_system(request.param))


def _correct(report):
    return [r for r in report.records if not r.expected_defect]


def test_correct_bundled_models_agree_to_rounding(bundled):
    """Every equation of every correct model <= 1e-12 of its terms' scale, with the map in
    closed form (no difference step: the tolerance is the rounding one), every constraint
    velocity <= 1e-12 m/s, and no term flagged, over 1,000 states."""
    assert bundled.states == 1000
    for r in _correct(bundled):
        assert r.passed, r.text
        assert not r.flagged, r.text
        if r.kind == "dynamics":
            assert r.tolerance == RELATIVE and r.value <= RELATIVE, (r.model, r.equation, r.value)
            assert r.bound == 0.0
        elif r.equation == "constraints":
            assert r.value <= KINEMATIC, r.text


def test_excess_reaction_torque_is_named_in_the_ball_equation_only():
    report = _check(get_system("shell_pendulum"), states=200, along=0)
    C = {r.equation: r for r in report.records
         if r.model == "analytic_excess" and r.twin == "mujoco_planar"}
    (term,) = C["theta_1"].flagged
    assert (term.kind, term.name) == ("input", "motor_torque")
    assert abs(term.coefficient - (-1.0)) <= 1e-9
    assert not C["theta_2"].flagged and C["theta_2"].passed
    assert C["theta_1"].passed and C["theta_1"].expected_defect
    for r in report.records:                  # every formulation, both twins: |coefficient| = 1
        if r.model.endswith("excess"):
            for t in r.flagged:
                assert t.kind == "input" and abs(abs(t.coefficient) - 1.0) <= 1e-9, t.text


def test_butterfly_outline_rule_is_a_kinematic_defect():
    report = _check(get_system("butterfly"), states=200, along=0)
    wrong = [r for r in report.records if r.model == "model1:outline-rule"]
    flagged = {(r.equation, t.kind) for r in wrong for t in r.flagged}
    assert flagged == {("constraints", "kinematics")}
    assert all(r.passed for r in wrong)
    slip = next(r for r in wrong if r.equation == "constraints").residual_max
    assert slip > 1e-3                         # m/s: far beyond the facets' allowance


def test_sphericle_printed_forms_are_named():
    report = _check(get_system("sphericle"), states=200, along=0)
    by_model = {}
    for r in report.records:
        by_model.setdefault(r.model, set()).update((t.kind, t.name.split("[")[0]) for t in r.flagged)
        assert r.passed, r.text
    assert by_model["analytic:dynamic(printed N)"] == {
        ("velocity", "even in the speeds (Coriolis, centrifugal)")}
    assert by_model["analytic:dynamic(printed inertia)"] == {("inertia", "M")}
    assert by_model["analytic:dynamic"] == set()


@pytest.mark.parametrize("defect", sorted(cart_pole.DEFECTS))
def test_a_users_mistake_is_named(defect):
    """The cart-pole by hand with one mistake: exactly the expected terms are flagged."""
    report = _check(cart_pole.system(defect, cart_pole.hand(defect)), states=200, along=10, jobs=1)
    flagged = {(r.equation, t.kind, t.name): t.coefficient for r in report.records for t in r.flagged}
    expected = cart_pole.DEFECTS[defect]
    assert set(flagged) == set(expected)
    for key, c in expected.items():
        if c is not None:
            assert abs(flagged[key] - c) <= 1e-9
    assert not report.passed


@pytest.mark.parametrize("name", ["lagrange", "hand", "hand_without_mass"])
def test_correct_user_models_agree(name):
    model = {"lagrange": cart_pole.lagrange, "hand": cart_pole.hand,
             "hand_without_mass": lambda: cart_pole.hand(with_mass=False)}[name]()
    report = _check(cart_pole.system(name, model), states=300, along=10, jobs=1)
    assert report.passed, [r.text for r in report.records if not r.passed]
    units = {r.equation: r.unit for r in report.records if r.kind == "dynamics"}
    assert units == ({"x_dot": "N", "theta_dot": "N m"} if name != "hand_without_mass" else
                     {"x_dot": "m/s^2", "theta_dot": "rad/s^2"}) or name == "lagrange"


def test_a_model_without_mass_matrix_is_compared_through_accelerations():
    """from_function without a mass matrix: a gravity sign error shows in the accelerations
    of both equations (the inertia couples them), in rad/s^2 and m/s^2."""
    report = _check(cart_pole.system("acc", cart_pole.hand("gravity_sign", with_mass=False)),
                    states=200, along=0, jobs=1)
    flagged = {(r.equation, t.kind) for r in report.records for t in r.flagged}
    assert ("theta_dot", "configuration") in flagged
    assert not any(t.kind == "inertia" for r in report.records for t in r.terms)


def test_a_sign_error_in_the_state_map_is_caught():
    report = _check(cart_pole.system("flip", cart_pole.hand(), flip=True), states=100, along=0,
                    jobs=1)
    state_map = next(r for r in report.records if r.equation == "state map")
    assert not state_map.passed
    assert [t.name for t in state_map.flagged] == ["qvel is the rate of qpos"]


def _cart_pole_drift(planted, model, t, x, u, p, xdot, udot):
    """The cart-pole map's d qvel/dt at held speeds is zero; ``planted`` is added to it."""
    return np.r_[0.0, planted] * np.ones(model.nv)


@pytest.mark.parametrize("which", ["correct", "wrong_drift", "wrong_jacobian"])
def test_a_users_closed_form_map_derivatives_are_checked(which):
    """A user's closed-form J and J'u are used, and compared with the map's differences: the
    correct ones give rounding with no difference bound; a wrong one fails the map check
    naming it (and the wrong J'u is then seen as an inertia-like term in the dynamics)."""
    from dataclasses import replace

    def jacobian(model, t, x, u, p):
        J = np.zeros((model.nv, 2))
        J[0, 0], J[1, 1] = 1.0, (-1.0 if which == "wrong_jacobian" else 1.0)
        return J
    system = replace(cart_pole.system(which, cart_pole.hand()), state_map_jacobian=jacobian,
                     state_map_drift=partial(_cart_pole_drift, 0.3 if which == "wrong_drift"
                                             else 0.0))
    report = _check(system, states=100, along=0, jobs=1)
    state_map = next(r for r in report.records if r.equation == "state map")
    names = [t.name for t in state_map.terms]
    assert "closed-form J'u matches the map's differences" in names
    if which == "correct":
        assert report.passed, [r.text for r in report.records if not r.passed]
        assert all(r.bound == 0.0 and r.relative <= RELATIVE
                   for r in report.records if r.kind == "dynamics")
        return
    assert not state_map.passed
    expected = {"wrong_drift": ["closed-form J'u matches the map's differences"],
                "wrong_jacobian": ["qvel affine in the speeds"]}[which]
    assert [t.name for t in state_map.flagged] == expected


def test_a_mass_matrix_that_depends_on_an_input_is_taken_at_each_input():
    """A correct model whose inertia depends on a prescribed coordinate (an input): the structured
    states at other inputs must use the mass matrix at their own inputs, or the configuration
    and input parts are misnamed (they were, when the sample's was reused)."""
    from crossval.core.equations import EquationModel, Sample, TwinMap
    from crossval.core.equations.attribution import Attributor
    from crossval.core.equations.spec import RELATIVE_TOLERANCE
    from crossval.core.equations.structured import Splitter
    I, m, k = 0.1 + 0.01, 0.5, 2.0          # the arm's and slider's inertia, the slider, spring

    def mass(t, x, tau):
        return np.array([[I + m * tau[0] ** 2]])

    def rhs(t, x, tau):
        return np.array([x[1], -k * x[0] / mass(t, x, tau)[0, 0]])

    def put(model, data, t, x, tau):
        data.qpos[:] = x[0], tau[0]
        data.qvel[:] = x[1], 0.0
    twin = TwinMap("mujoco", ROOT / "tests" / "data" / "prescribed_slide.xml", put)
    model = EquationModel("slide", ("omega",), ("rad/s",), (1,), ("s",), rhs, (twin,),
                          lambda rng: Sample(0.0, rng.normal(size=2), rng.normal(size=1)),
                          mass_matrix=mass)
    rng = np.random.default_rng(0)
    splitter = Splitter(model, TwinProbe(model, twin))
    parts = splitter.split([model.draw(rng) for _ in range(20)])
    (record,) = Attributor("slide", model, "mujoco", RELATIVE_TOLERANCE, splitter).dynamics(parts,
                                                                                          0.0)
    assert record.passed and not record.flagged, [t.text for t in record.flagged]
    assert record.value <= record.tolerance <= 1e-10       # the map is differenced: its bound


@pytest.mark.parametrize("fault", ["shape", "nan"])
def test_a_closed_form_of_the_wrong_shape_or_not_finite_is_refused_naming_the_field(fault):
    from dataclasses import replace

    from crossval.core.errors import ModelError
    if fault == "shape":
        system = replace(cart_pole.system("shape", cart_pole.hand()),
                         state_map_jacobian=lambda model, t, x, u, p: np.eye(2)[:, :1])
        match = r"state_map_jacobian returned shape \(2, 1\), expected \(2, 2\)"
    else:
        system = replace(cart_pole.system("nan", cart_pole.hand()),
                         state_map_drift=lambda model, t, x, u, p, xdot, udot: np.full(2, np.nan))
        match = r"state_map_drift returned a non-finite value at t = "
    with pytest.raises(ModelError, match=match):
        _check(system, states=5, along=0, jobs=1)


def test_results_do_not_depend_on_jobs_and_are_seeded():
    """With two processes each family's samples are split into runs evaluated apart (here
    two), then judged together: the records are those of one process, bit for bit."""
    from crossval.core.equations.check import chunks
    system = get_system("sphericle")
    assert len(chunks(270, 1, 2)) == 2
    a = _check(system, states=250, along=5, jobs=1).to_json()
    b = _check(system, states=250, along=5, jobs=2).to_json()
    for r in a["records"] + b["records"]:
        r.pop("wall_s")
    for timing in ("wall_s", "stages_s"):
        a.pop(timing), b.pop(timing)
    assert a == b
    c = _check(system, states=250, along=5, jobs=1, seed=7).to_json()
    assert c["records"][0]["residual_max"] != a["records"][0]["residual_max"]


def test_json_layout():
    report = _check(get_system("shell_pendulum"), states=20, along=0, jobs=1)
    data = json.loads(json.dumps(report.to_json()))
    assert data["system"] == "shell_pendulum"
    rec = data["records"][0]
    for key in ("model", "twin", "equation", "kind", "residual_max", "scale", "relative",
                "tolerance", "passed", "expected_defect", "terms"):
        assert key in rec
    assert rec["kind"] in ("dynamics", "kinematics")
    term = rec["terms"][0]
    for key in ("kind", "name", "value", "coefficient", "flagged", "text"):
        assert key in term
    assert {t["kind"] for r in data["records"] for t in r["terms"]} <= {
        "configuration", "input", "velocity", "inertia", "kinematics"}


def test_the_pipeline_stages_equal_mj_forward():
    """MuJoCo's terms from the stages the probe runs equal mj_forward's (contacts on)."""
    system = get_system("butterfly")
    paths, params = load(system)
    model = system.equations(params, paths, {}).models[0]
    probe = TwinProbe(model, model.twins[0])
    s = model.draw(np.random.default_rng(3))
    f = probe.forces(s.t, s.x, s.tau)
    probe.put(s.t, s.x, s.tau)
    mujoco.mj_forward(probe.m, probe.d)
    M = np.zeros((probe.m.nv, probe.m.nv))
    mujoco.mj_fullM(probe.m, probe.d, M)
    assert np.array_equal(M, f.M) and np.array_equal(probe.d.qfrc_bias, f.bias)
    assert np.array_equal(probe.d.qfrc_passive, f.passive)
    assert np.array_equal(probe.d.qfrc_actuator, f.actuator)


def test_the_stencil_bound_covers_its_error():
    for w in (0.5, 5.0, 40.0):
        f = lambda s: np.array([np.sin(w * s + 0.3), np.exp(0.2 * w * s)])   # noqa: E731
        exact = np.array([w * np.cos(0.3), 0.2 * w])
        d, bound, h = stencil.best_step(f, stencil.flow_steps(w))
        assert np.all(np.abs(d - exact) <= bound)
        assert np.all(bound <= 1e-12 * np.abs(exact))


def test_cli_equations(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "crossval.cli", *a], cwd=tmp_path,  # noqa: E731
                                    capture_output=True, text=True)
    out = run("equations", "sphericle", "--states", "20", "--along", "0", "--json", "eq.json")
    assert out.returncode == 0, out.stderr
    assert "defect named" in out.stdout and json.loads((tmp_path / "eq.json").read_text())["passed"]
    wrong = tmp_path / "wrong_cart_pole.py"
    wrong.write_text(f"import sys\nsys.path.insert(0, {str(ROOT / 'tests')!r})\n"
                     "import cart_pole\nfrom crossval.systems import register\n"
                     "SYSTEM = register(cart_pole.system('cart_pole_wrong', "
                     "cart_pole.hand('input_gain')))\n")
    out = run("--systems", str(wrong), "equations", "cart_pole_wrong", "--states", "20")
    assert out.returncode == 1, out.stderr
    assert "+1.000000 x F" in out.stdout
    out = run("equations", "sphericle", "--states", "0")
    assert out.returncode == 2 and "--states" in out.stderr
