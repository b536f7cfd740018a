"""Unit tests of the harness core (``run``, records, parallel, studies) on a fake system.

The fake system's sides are pure Python formulas returning trajectories with
known differences, so every judged value, wall time, verdict and record order
is known in advance; no MuJoCo model runs except the tiny MJCF written here
for :func:`crossval.core.studies.retimed`.
"""
from __future__ import annotations

import functools
import json
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crossval.core import studies as core_studies
from crossval.core.contract import Checks, Comparison, Scenario, Side, System
from crossval.core.errors import ModelError, UsageError
from crossval.core.harness import execute, run
from crossval.core.metrics import max_abs, peak_abs
from crossval.core.records import CaseRecord, Tolerance, judge
from crossval.core.signals import Held, OpenLoop, Step, held_samples
from crossval.core.trajectory import Trajectory

TS = 0.1
SHIFT = 0.002          # mujoco side: x + SHIFT t, so max |dx| = SHIFT t_final
DELTA = 1e-3           # corrected side: x + DELTA


@dataclass(frozen=True)
class Params:
    gain: float


def _formula(scenario: Scenario, gain: float, shift: float, wall: float, slip: float) -> Trajectory:
    """x = gain t^2 + shift t + cumulated held input; label left wrong on purpose."""
    n = scenario.periods
    u = held_samples(scenario.law(), n)[:, 0]
    t = TS * np.arange(n + 1)
    x = gain * t ** 2 + shift * t + np.concatenate([[0.0], np.cumsum(u) * TS])
    return Trajectory("unlabelled", t, {"x": x}, inputs={"u": u},
                      diagnostics={"slip": np.full(n + 1, slip)}, meta={"wall_s": wall})


def _needing(scenario: Scenario, *, analytic: Trajectory) -> Trajectory:
    return Trajectory("corrected", analytic.time, {"x": analytic["x"] + DELTA},
                      inputs=dict(analytic.inputs), meta={"wall_s": 0.125})


def _study(order: float) -> dict:
    return {"order": order}


def _hook(scenario: Scenario) -> Scenario:
    """The ``law=`` hook: a user's held values replace the scenario's input."""
    values = np.arange(scenario.periods, dtype=float)
    return replace(scenario, law=functools.partial(Held, ("u",), values, TS))


class FakeSystem(System):
    name = "fake"
    title = "A made-up system"
    citation = "none"
    models = ()
    required_names = {}

    def __init__(self):
        self.prepared: list[str] = []

    def load(self, mjcf: Path) -> Params:
        text = Path(mjcf).read_text().strip()
        if not text:
            raise ModelError(mjcf, "empty file")
        return Params(float(text))

    def scenarios(self, params, quick=False):
        t_final = 0.5 if quick else 1.0
        law = functools.partial(OpenLoop, {"u": Step(2.0, 0.3)}, TS)
        return {"a": Scenario("a", t_final, TS, law),
                "b": Scenario("b", 2 * t_final, TS, law, description="slipping")}

    def sides(self, params, mjcfs, scenario, quick=False):
        slip = 0.5 if scenario.name == "b" else 0.0
        return [Side("corrected", "analytic", functools.partial(_needing, scenario), cost=10.0,
                     needs=("analytic",)),
                Side("analytic", "analytic",
                     functools.partial(_formula, scenario, params.gain, 0.0, 0.25, 0.0), cost=1.0),
                Side("mujoco", "mujoco",
                     functools.partial(_formula, scenario, params.gain, SHIFT, 0.5, slip),
                     cost=5.0)]

    def premises(self, params, scenario, runs):
        return [Comparison("scenario_premise", "mujoco", "slip",
                           lambda r: peak_abs(r["mujoco"], "slip"),
                           Tolerance(0.1, "no-slip premise of the made-up model"), premise=True)]

    def comparisons(self, params, scenario, runs):
        return [Comparison("analytic", "mujoco", "max_abs x",
                           lambda r: max_abs(r["analytic"], r["mujoco"], "x"),
                           Tolerance(0.01, "made-up limit above SHIFT t_final")),
                Comparison("analytic", "mujoco", "max_abs u",
                           lambda r: max_abs(r["analytic"], r["mujoco"], "u"),
                           Tolerance(0.0, "same held input on both sides")),
                Comparison("analytic", "corrected", "max_abs x",
                           lambda r: max_abs(r["analytic"], r["corrected"], "x"),
                           Tolerance(1e-6, "made-up limit below DELTA"), wall_s=7.0)]

    def prepare(self, params, sides):
        self.prepared = [s.label for s in sides]

    def checks(self, params, mjcfs, quick=False):
        return Checks([judge(self.name, "-", "derivation", "print", "residual", 0.0,
                             Tolerance(1e-12, "exact algebra"), 0.0)])

    def studies(self, params, mjcfs):
        return [Side("order_study", "study", functools.partial(_study, 2.0), cost=3.0)]

    def study_records(self, params, results):
        return [judge(self.name, "study", "theory", "order_study", "order",
                      results["order_study"]["order"], None, 0.0)]


@pytest.fixture
def mjcf(tmp_path):
    path = tmp_path / "fake.xml"
    path.write_text("1.5\n")
    return path


def _keys(result):
    return [(r.scenario, r.reference, r.candidate, r.metric) for r in result.records]


# -- run -----------------------------------------------------------------------------------
def test_run_judges_every_comparison_with_known_values(mjcf):
    result = run(FakeSystem(), [mjcf], ["a"], checks=False)
    assert result.mjcfs == [mjcf] and result.params == Params(1.5) and result.jobs == 1
    premise, x, u, corrected = result.scenarios["a"].records     # premises first
    assert (premise.metric, premise.value, premise.verdict, premise.premise) == \
        ("slip", 0.0, "ok", True)
    assert x.value == pytest.approx(SHIFT * 1.0, rel=1e-12) and x.verdict == "ok"
    assert x.note == "made-up limit above SHIFT t_final" and x.tolerance == 0.01
    assert x.wall_s == 0.5                           # the candidate side's wall time
    assert u.value == 0.0 and u.verdict == "ok"
    assert corrected.value == pytest.approx(DELTA, rel=1e-9) and corrected.verdict == "fail"
    assert corrected.wall_s == 7.0                   # the comparison's own wall time wins
    assert all(r.system == "fake" and r.scenario == "a" for r in result.records)


def test_runs_are_relabelled_and_kept_in_the_systems_order(mjcf):
    res = run(FakeSystem(), [mjcf], ["a"], checks=False).scenarios["a"]
    assert list(res.runs) == ["corrected", "analytic", "mujoco"]
    assert [t.label for t in res.runs.values()] == ["corrected", "analytic", "mujoco"]
    assert res.wall_s == pytest.approx(0.125 + 0.25 + 0.5)
    # the held input reached the sides: Step(2, 0.3) sampled at the midpoints (0.35 on)
    np.testing.assert_array_equal(res.runs["analytic"].inputs["u"], [0, 0, 0, 2, 2, 2, 2, 2, 2, 2])


def test_sides_with_needs_run_after_what_they_need(mjcf):
    labels = []
    result = run(FakeSystem(), [mjcf], studies=True, checks=False, progress=labels.append)
    # longest ready side first (mujoco 5, study 3, analytic 1); no waves: the side that needs
    # its scenario's analytic run is ready, and starts, as soon as that one is done
    assert labels == ["mujoco", "mujoco", "order_study", "analytic", "corrected", "analytic",
                      "corrected"]
    for res in result.scenarios.values():
        np.testing.assert_allclose(res.runs["corrected"]["x"], res.runs["analytic"]["x"] + DELTA,
                                   rtol=0, atol=1e-15)


def test_unmet_needs_are_refused():
    side = Side("lonely", "analytic", functools.partial(_study, 1.0), needs=("ghost",))
    with pytest.raises(ValueError, match="unmet needs.*lonely"):
        execute([("a", side)], 1, None)


def test_scenario_selection(mjcf):
    system = FakeSystem()
    assert list(run(system, [mjcf], checks=False).scenarios) == ["a", "b"]
    assert list(run(system, [mjcf], ["b"], checks=False).scenarios) == ["b"]
    assert list(run(system, [mjcf], ["b", "a", "b"], checks=False).scenarios) == ["b", "a"]
    quick = run(system, [mjcf], ["a"], quick=True, checks=False).scenarios["a"]
    assert quick.scenario.periods == 5 and len(quick.runs["analytic"].time) == 6


def test_unknown_scenario_is_a_usage_error_listing_the_choices(mjcf):
    with pytest.raises(UsageError, match=r"system fake has no scenario 'zz' \(choose from a, b\)"):
        run(FakeSystem(), [mjcf], ["a", "zz"])


def test_premises_are_marked_and_a_failed_one_is_outside(mjcf):
    result = run(FakeSystem(), [mjcf], checks=False)
    premise = result.scenarios["b"].records[0]
    assert premise.premise and premise.value == 0.5 and not premise.passed
    assert premise.verdict == "outside" and premise.reference == "scenario_premise"
    assert result.outside == [premise]
    assert not any(r.premise for r in result.scenarios["b"].records[1:])


def test_records_order_checks_scenarios_studies(mjcf):
    system = FakeSystem()
    result = run(system, [mjcf], ["b", "a"], studies=True)
    keys = _keys(result)
    scen = [("b", "scenario_premise", "mujoco", "slip"), ("b", "analytic", "mujoco", "max_abs x"),
            ("b", "analytic", "mujoco", "max_abs u"), ("b", "analytic", "corrected", "max_abs x")]
    scen += [("a",) + k[1:] for k in scen]
    assert keys == [("-", "derivation", "print", "residual")] + scen + \
        [("study", "theory", "order_study", "order")]
    assert result.studies == {"order_study": {"order": 2.0}}
    assert result.study_records[0].verdict == "info"
    assert system.prepared == ["corrected", "analytic", "mujoco"] * 2 + ["order_study"]
    bare = run(system, [mjcf], ["a"], checks=False)
    assert bare.checks.records == [] and bare.studies == {} and bare.study_records == []


def test_parallel_run_is_bit_identical_to_serial(mjcf):
    serial = run(FakeSystem(), [mjcf], studies=True, jobs=1)
    parallel = run(FakeSystem(), [mjcf], studies=True, jobs=2)
    assert parallel.jobs == 2
    assert [r.to_json() for r in parallel.records] == [r.to_json() for r in serial.records]
    for name, res in serial.scenarios.items():
        other = parallel.scenarios[name].runs
        assert list(other) == list(res.runs)
        for label, traj in res.runs.items():
            for key in ("x",):
                assert other[label][key].tobytes() == traj[key].tobytes()
            assert other[label].inputs["u"].tobytes() == traj.inputs["u"].tobytes()
    assert parallel.studies == serial.studies


@pytest.mark.parametrize("jobs", [0, -1])
def test_jobs_below_one_are_refused(mjcf, jobs):
    with pytest.raises(UsageError, match=f"--jobs must be at least 1, not {jobs}"):
        run(FakeSystem(), [mjcf], jobs=jobs)


@pytest.mark.parametrize("jobs", [1, 2])
def test_law_hook_replaces_the_scenarios_input(mjcf, jobs):
    result = run(FakeSystem(), [mjcf], ["a"], law=_hook, jobs=jobs, checks=False)
    res = result.scenarios["a"]
    np.testing.assert_array_equal(res.runs["mujoco"].inputs["u"], np.arange(10.0))
    t = TS * np.arange(11)
    cum = np.concatenate([[0.0], np.cumsum(np.arange(10.0)) * TS])
    np.testing.assert_allclose(res.runs["analytic"]["x"], 1.5 * t ** 2 + cum, rtol=1e-14)
    assert isinstance(res.scenario.law(), Held)


def test_files_describing_different_robots_are_refused(tmp_path, mjcf):
    other = tmp_path / "other.xml"
    other.write_text("2.5\n")
    with pytest.raises(ModelError, match=r"other\.xml: describes a different robot .*gain"):
        run(FakeSystem(), [mjcf, other])
    same = tmp_path / "same.xml"
    same.write_text("1.5\n")
    assert run(FakeSystem(), [mjcf, same], ["a"], checks=False).mjcfs == [mjcf, same]
    empty = tmp_path / "empty.xml"
    empty.write_text("")
    with pytest.raises(ModelError, match=r"empty\.xml: empty file"):
        run(FakeSystem(), [empty])


# -- records -------------------------------------------------------------------------------
def test_tolerance_bounds():
    upper, lower = Tolerance(1.0, "r"), Tolerance(1.0, "r", "min")
    assert upper.admits(1.0) and upper.admits(-5.0) and not upper.admits(1.0 + 1e-12)
    assert lower.admits(1.0) and lower.admits(7.0) and not lower.admits(1.0 - 1e-12)
    for bad in (float("nan"), float("inf"), float("-inf")):
        assert not upper.admits(bad) and not lower.admits(bad)
        assert not Tolerance(None, "reported only").admits(bad)
    assert Tolerance(None, "reported only").admits(1e300)


@pytest.mark.parametrize("reason", ["", "   "])
def test_tolerance_without_reason_is_refused(reason):
    with pytest.raises(ValueError, match="needs its reason"):
        Tolerance(1.0, reason)


def test_tolerance_bound_is_max_or_min():
    with pytest.raises(ValueError, match="bound must be"):
        Tolerance(1.0, "r", "between")


def test_judge():
    r = judge("s", "sc", "ref", "cand", "m", 0.5, Tolerance(1.0, "why"), 2.0)
    assert (r.passed, r.tolerance, r.note, r.bound, r.wall_s, r.premise) == \
        (True, 1.0, "why", "max", 2.0, False)
    r = judge("s", "sc", "ref", "cand", "m", 0.5, 1.0, 0.0, bound="min", note="must differ")
    assert (r.passed, r.bound, r.note, r.verdict) == (False, "min", "must differ", "fail")
    r = judge("s", "sc", "ref", "cand", "m", float("nan"), Tolerance(1.0, "why"), 0.0)
    assert not r.passed and r.verdict == "fail"
    info = judge("s", "sc", "ref", "cand", "order", 3.9, None, 0.0)
    assert (info.passed, info.tolerance, info.note, info.verdict) == \
        (True, None, "informational", "info")
    bad = judge("s", "sc", "ref", "cand", "order", float("inf"), None, 0.0)
    assert not bad.passed and bad.verdict == "fail"
    assert judge("s", "sc", "p", "c", "m", np.float32(2.0), 1, 0).value == 2.0
    assert type(judge("s", "sc", "p", "c", "m", np.float64(0.5), 1, 0).value) is float


@pytest.mark.parametrize("tolerance, passed, premise, verdict", [
    (1.0, True, False, "ok"), (1.0, False, False, "fail"), (1.0, False, True, "outside"),
    (1.0, True, True, "ok"), (None, True, False, "info"), (None, False, False, "fail")])
def test_case_record_verdict(tolerance, passed, premise, verdict):
    r = CaseRecord("s", "sc", "ref", "cand", "m", 0.5, tolerance, passed, 0.0, premise=premise)
    assert r.verdict == verdict


def test_to_json_keeps_the_stable_layout():
    r = judge("s", "sc", "ref", "cand", "m", np.float64(0.5), Tolerance(1.0, "why"), 2.0,
              premise=True)
    d = r.to_json()
    assert list(d) == ["system", "scenario", "reference", "candidate", "metric", "value",
                       "tolerance", "passed", "wall_s", "bound", "note", "model", "premise",
                       "expected", "verdict"]
    assert d == {"system": "s", "scenario": "sc", "reference": "ref", "candidate": "cand",
                 "metric": "m", "value": 0.5, "tolerance": 1.0, "passed": True, "wall_s": 2.0,
                 "bound": "max", "note": "why", "model": "", "premise": True, "expected": False,
                 "verdict": "ok"}
    assert json.loads(json.dumps(d)) == d


# -- studies -------------------------------------------------------------------------------
TINY_MJCF = """<mujoco model="tiny">
  <option timestep="0.01" integrator="Euler"/>
  <worldbody><body name="wheel"><joint name="axle" type="hinge"/>
    <geom type="sphere" size="0.1" mass="1"/></body></worldbody>
  <actuator><motor name="drive" joint="axle" gear="1"/></actuator>
</mujoco>
"""


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.xml"
    path.write_text(TINY_MJCF)
    return path


def test_retimed_sets_timestep_integrator_and_device_edit(tiny):
    seen = []

    def edit(spec, dt, integrator):
        seen.append((dt, integrator))
        spec.actuators[0].gear[0] = 1.0 / dt
    model = core_studies.retimed(tiny, 0.002, "RK4", edit)
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.actuator_gear[0, 0] == pytest.approx(500.0)
    assert seen == [(0.002, "RK4")]
    kept = core_studies.retimed(tiny, 0.005)
    assert kept.opt.timestep == 0.005 and kept.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert tiny.read_text() == TINY_MJCF                      # the file itself is untouched


class PowerLawTwin(FakeSystem):
    """A twin whose error is exactly c dt^p, p read from the compiled model's integrator."""

    ORDERS = {int(mujoco.mjtIntegrator.mjINT_RK4): 4.0, int(mujoco.mjtIntegrator.mjINT_EULER): 1.0}

    def simulate_reference(self, params, scenario):
        return _formula(scenario, params.gain, 0.0, 0.0, 0.0)

    def simulate_twin(self, params, model, path, scenario):
        ref = self.simulate_reference(params, scenario)
        dt, p = model.opt.timestep, self.ORDERS[int(model.opt.integrator)]
        x = ref["x"] + 3.0 * dt ** p * np.linspace(-1.0, 0.5, len(ref.time))
        return Trajectory("twin", ref.time, {"x": x}, diagnostics={"dev": np.full(len(x), dt)})


def test_convergence_study_observes_the_order_of_the_error(tiny):
    scenario = FakeSystem().scenarios(Params(1.0))["a"]
    spec = core_studies.ConvergenceSpec(scenario, (0.01, 0.005, 0.0025), ("RK4", "Euler"),
                                        "x", device="dev")
    points, orders = core_studies.convergence_study(PowerLawTwin(), Params(1.0), tiny, spec)
    assert orders == {"RK4": pytest.approx(4.0, abs=1e-9), "Euler": pytest.approx(1.0, abs=1e-9)}
    assert [(p.integrator, p.timestep) for p in points] == \
        [(i, dt) for i in ("RK4", "Euler") for dt in (0.01, 0.005, 0.0025)]
    for p in points:                       # largest |error| is at the first sample: 3 dt^p
        assert p.error == pytest.approx(3.0 * p.timestep ** orders[p.integrator], rel=1e-6)
        assert p.device == p.timestep and p.wall_s >= 0.0


class SignedDeviceTwin(PowerLawTwin):
    """The device's largest magnitude is a negative value (-5 dt), beside a positive dt."""

    def simulate_twin(self, params, model, path, scenario):
        traj = super().simulate_twin(params, model, path, scenario)
        dev = np.full(len(traj.time), model.opt.timestep)
        dev[len(dev) // 2] = -5.0 * model.opt.timestep
        traj.diagnostics["dev"] = dev
        return traj


def test_convergence_study_reports_the_device_by_its_largest_magnitude(tiny):
    """A device violation is a size: -5 dt is reported as 5 dt, not dt (the largest signed value)."""
    scenario = FakeSystem().scenarios(Params(1.0))["a"]
    spec = core_studies.ConvergenceSpec(scenario, (0.01, 0.005), ("Euler",), "x", device="dev")
    points, _ = core_studies.convergence_study(SignedDeviceTwin(), Params(1.0), tiny, spec)
    assert [p.device for p in points] == [pytest.approx(5.0 * p.timestep) for p in points]


def test_a_tolerance_not_below_the_quantity_it_bounds_fails_and_says_so():
    """A position figure divided by a tiny radius becomes an angle tolerance larger than any
    angle of the run: such a record could never fail, so it fails, with the reason."""
    from crossval.core.harness import judge_all
    t = np.linspace(0.0, 1.0, 11)
    runs = {"ref": Trajectory("ref", t, {"angle": 0.3 * t}),
            "idle": Trajectory("idle", t, {"angle": 0 * t}),
            "close": Trajectory("close", t, {"angle": 0.3 * t + 1e-3})}

    def compare(cand, limit, scaled=True):
        return Comparison("ref", cand, "angle_max_abs_rad",
                          lambda r: float(np.max(np.abs(r["ref"]["angle"] - r[cand]["angle"]))),
                          Tolerance(limit, "a position figure / R"),
                          scale=(lambda r: float(np.max(np.abs(r["ref"]["angle"])))) if scaled else None)
    judged = judge_all(FakeSystem(), "a", [compare("idle", 2.0), compare("idle", 2.0, False),
                                           compare("close", 2.0), compare("close", 0.01)], runs)
    assert [r.verdict for r in judged] == ["fail", "ok", "fail", "ok"]
    assert "the tolerance 2 is not below the quantity it bounds (0.3)" in judged[0].note
