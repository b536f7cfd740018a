"""Tests of the Sphericle through the public System contract: MuJoCo agreement, premises,
errata, the report section, figures and animation (the analytic side and bad MJCF:
``test_sphericle_model.py``; the compiled backends and the rollout twin:
``test_sphericle_backends.py``). One module-scoped ``harness.run(SYSTEM, checks=True,
studies=True, jobs=2)`` feeds the agreement and errata tests."""
from __future__ import annotations

import dataclasses
import json
from functools import partial

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pytest

from analytic.sphericle.rotations import quat_to_mat, quats_to_mats, shell_chart, shell_rotation
from crossval.core import harness
from crossval.core.errors import ModelError, SimulationError, UsageError
from crossval.core.signals import DiscretePI, OpenLoop, SineSquaredPulse, Step, Zero
from crossval.systems import get_system, recognise
from crossval.systems.sphericle import SYSTEM, Sphericle, scenarios, sides, twin

from sphericle_common import DEFAULT_MODEL, RICHARDSON, XML  # noqa: E402
import sphericle_common  # noqa: E402

params = sphericle_common.params          # the shared fixture: SYSTEM.load of the bundled file


def _write(tmp_path, text, name="bad.xml"):
    p = tmp_path / name
    p.write_text(text)
    return p




# ------------------------------------------------- MuJoCo agreement + report ---
@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("sphericle_report")


@pytest.fixture(scope="module")
def result():
    return harness.run(SYSTEM, checks=True, studies=True, jobs=2)


@pytest.fixture(scope="module")
def written(result, report_dir):
    return SYSTEM.figures(result, report_dir)


@pytest.fixture(scope="module")
def section(result, written):
    return SYSTEM.section(result)


def test_report_all_cases_pass(result):
    bad = [(c.scenario, c.metric, c.value, c.tolerance, c.verdict) for c in result.records
           if c.verdict in ("fail", "outside")]
    assert not bad
    judged = [c for c in result.records if c.tolerance is not None]
    assert len(judged) >= 15
    rows = json.loads(json.dumps([c.to_json() for c in result.records]))      # summary.json layout, plain types
    assert all(type(d["passed"]) is bool and type(d["premise"]) is bool for d in rows)
    for c in result.records:
        assert c.system == "sphericle" and np.isfinite(c.value)
        assert c.metric.endswith(("_m", "_rad", "_rad_s", "_kg_m2", "_s", "_analytic", "_mujoco", "order", "_rel",
                                  "12state", "longitudinal", "_N", "_ratio_max", "_m_s"))


def _case(result, scenario, metric, candidate="mujoco", reference=None):
    hits = [c for c in result.records if c.scenario == scenario and c.metric == metric and c.candidate == candidate
            and c.reference not in ("analytic:dynamic(printed N)", "scenario_premise")
            and (reference is None or c.reference == reference)]
    assert len(hits) == 1, (scenario, metric, candidate, hits)
    return hits[0]


AGREEMENT = [
    ("turning", "track_8s_max_abs_m", 1e-4),
    ("turning", "track_max_abs_m", 1e-4),
    ("turning", "shell_angvel_max_abs_rad_s", 8.5e-4),
    ("turning", "cart_orientation_max_rad", 8.5e-4),
    ("straight", "shell_x_max_abs_m", 1.5e-5),
    ("straight", "cart_pitch_max_abs_rad", 2.3e-5),
    ("free_swing", "energy_rel_drift_mujoco", 9.8e-4),
]


@pytest.mark.parametrize("scenario,metric,tol", AGREEMENT)
def test_agreement_thresholds(result, scenario, metric, tol):
    c = _case(result, scenario, metric)
    assert c.value <= c.tolerance <= 1.11 * tol


@pytest.mark.parametrize("key", sorted(scenarios.DEFAULT_MODEL_TOL))
def test_computed_tolerances_match_former_constants(result, key):
    """Step-doubling tolerances on the default model: the former fixed 1.5 c dt were measured at
    dt = 1e-4 s; at the MJCF's 5e-5 s the integrator's part halves and the contact floor (which
    those constants left out) stays, so the computed tolerance lies between 0.45 and 1 times them."""
    c = _case(result, *key)
    assert "step-doubling" in c.note
    assert 0.45 * scenarios.DEFAULT_MODEL_TOL[key] <= c.tolerance <= scenarios.DEFAULT_MODEL_TOL[key]


def test_convergence_first_order(result):
    c = _case(result, "turning", "convergence_order", "mujoco(dt sweep)")
    assert 0.9 <= c.value <= 1.2 and c.passed and c.tolerance == 0.9 and c.bound == "min"
    errs = sorted((float(x.candidate.split("=")[1].rstrip(")")), x.value) for x in result.records
                  if x.metric == "track_8s_max_abs_m" and x.candidate.startswith("mujoco(dt="))
    assert len(errs) == 5 and errs[0][1] < errs[-1][1] / 10
    # the study's run at the MJCF timestep is the scenario's run: same track error
    assert dict(errs)[5e-5] == _case(result, "turning", "track_8s_max_abs_m").value


def test_whole_turning_run_meets_the_track_aim(result):
    """The headline figure: the floor track over the whole 10 s run, against the 1e-4 m aim."""
    c = _case(result, "turning", "track_max_abs_m")
    assert c.tolerance == scenarios.TRACK_AIM.limit == 1e-4 and c.passed
    assert c.value >= _case(result, "turning", "track_8s_max_abs_m").value


def test_printed_n_variant_detected(result):
    c = _case(result, "turning", "track_8s_max_abs_m", "mujoco")
    bad = [x for x in result.records if x.reference == "analytic:dynamic(printed N)"]
    assert len(bad) == 1 and bad[0].bound == "min" and bad[0].passed
    assert bad[0].value > 1000 * c.value


def test_constraint_violations_small(result):
    assert _case(result, "turning", "side_slip_rate_max_rad_s").value < 1e-6
    assert _case(result, "turning", "spin_rate_max_rad_s").value < 1e-7
    assert _case(result, "turning", "contact_slip_speed_max_m_s").value < 1e-6
    assert _case(result, "turning", "penetration_max_m").value < 2e-6
    # free swing: without the damper preload the release slipped at 7.3e-4 m/s for ~3 ms
    assert _case(result, "free_swing", "contact_slip_speed_max_m_s").value < 2e-5
    assert _case(result, "free_swing", "start_side_slip_preload_rad_s").value > 1e-7
    assert _case(result, "turning", "settle_residual_speed_max_m_s").value < 1e-6
    assert _case(result, "turning", "settle_residual_rate_max_rad_s").value < 1e-6


PREMISES = ("floor_contact_normal_force_min_N", "tangential_to_normal_force_ratio_max",
            "contact_slip_speed_mean_m_s", "side_slip_rate_mean_rad_s")


def test_premises_judged_and_inside(result):
    """Every scenario judges the four premises, each with its reason, all inside for the bundled model."""
    for sc in ("straight", "turning", "kinematic", "free_swing"):
        prem = {r.metric: r for r in result.records if r.scenario == sc and r.reference == "scenario_premise"}
        assert set(prem) == set(PREMISES), sc
        for r in prem.values():
            assert r.premise and r.tolerance is not None and r.note.strip() and r.verdict == "ok", (sc, r)
        assert prem["floor_contact_normal_force_min_N"].bound == "min"
        assert prem["floor_contact_normal_force_min_N"].value > 25.0          # ~ the weight, 29.4 N
        assert prem["tangential_to_normal_force_ratio_max"].tolerance == pytest.approx(0.9)   # 0.9 mu, mu = 1
    # the slip bound is the track budget over the duration: 1e-4 m / 10 s; the mean is below the peak
    slip = [r for r in result.records if r.scenario == "turning" and r.reference == "scenario_premise"
            and r.metric == "contact_slip_speed_mean_m_s"][0]
    assert slip.tolerance == pytest.approx(1e-5)
    assert 0 < slip.value < _case(result, "turning", "contact_slip_speed_max_m_s").value


def _lift_off(sc):
    """u_f = 2 sin^2(pi t / 2) N for 2 s, then u_tau = 0.05 N m (7 s): the shell leaves the floor."""
    law = partial(OpenLoop, {"drive_forward": SineSquaredPulse(2.0, 2.0), "drive_turn": Step(0.05, 2.0)}, 0.01)
    return dataclasses.replace(sc, law=law, t_final=7.0)


def test_premises_flag_lift_off(params):
    """Driven hard, the shell loses floor contact at ~6.5 s: the run is outside the analytic model."""
    sc = _lift_off(SYSTEM.scenarios(params)["turning"])
    runs = {"mujoco": sides.run_mujoco(str(DEFAULT_MODEL), params, sc)}
    recs = harness.judge_all(SYSTEM, sc.name, SYSTEM.premises(params, sc, runs), runs)
    prem = {r.metric: r for r in recs}
    assert all(r.reference == "scenario_premise" and r.premise for r in recs)
    assert prem["floor_contact_normal_force_min_N"].verdict == "outside"
    assert prem["floor_contact_normal_force_min_N"].value == 0.0
    assert prem["contact_slip_speed_mean_m_s"].verdict == "outside"
    assert prem["contact_slip_speed_mean_m_s"].value > 100 * prem["contact_slip_speed_mean_m_s"].tolerance
    m = runs["mujoco"]
    assert m["slip_speed"].max() > 1e-2
    t_lost = (np.flatnonzero(m["contact_count"] == 0)[0] + 1) * m.meta["timestep"]
    assert 6.0 < t_lost < 7.0
    assert f"first below it at t = {t_lost:.4g} s" in prem["floor_contact_normal_force_min_N"].note


def test_premises_flag_slip_on_low_friction(tmp_path):
    """mu = 0.02: the straight roll slips (~5.6e-2 m/s): rolling and cone premises are outside,
    through the harness's law hook (the first second, where the slip peaks at 0.64 s)."""
    path = _write(tmp_path, XML.replace('friction="1.0 0.05 0"', 'friction="0.02 0.05 0"'), "mu002.xml")
    first_second = lambda sc: dataclasses.replace(sc, t_final=1.0)       # noqa: E731
    res = harness.run(SYSTEM, mjcfs=[path], scenarios=["straight"], quick=True, checks=False, law=first_second)
    prem = {r.metric: r for r in res.records if r.reference == "scenario_premise"}
    assert prem["contact_slip_speed_mean_m_s"].verdict == "outside"
    assert 4e-2 < _case(res, "straight", "contact_slip_speed_max_m_s", reference="constraint").value < 8e-2
    assert prem["tangential_to_normal_force_ratio_max"].verdict == "outside"
    assert prem["tangential_to_normal_force_ratio_max"].value == pytest.approx(0.02, rel=1e-6)   # saturated
    assert prem["side_slip_rate_mean_rad_s"].verdict == "ok"
    assert res.outside and not any(r.verdict == "outside" for r in res.records if not r.premise)


def test_kinematic_and_large_rotation(result):
    assert _case(result, "kinematic", "track_max_abs_m").passed
    assert _case(result, "turning", "shell_rotation_total_rad", "analytic:dynamic").value > 2 * np.pi
    # the turning run's contact point passes (within 1e-3 rad) through the chart pole v = pi/2
    assert _case(result, "turning", "chart_v_max_abs_rad", "analytic:dynamic").value > np.pi / 2 - 1e-3
    assert abs(shell_chart(quat_to_mat(scenarios.TURNING_SHELL_QUAT0))[1]) < 1.2      # started well away from it
    # ... and both sides still agree there (global orientation, no chart in either integrator)
    assert _case(result, "turning", "shell_orientation_max_rad", RICHARDSON).passed


def test_vectorized_quaternions():
    rng = np.random.default_rng(5)
    q = rng.normal(size=(6, 4))
    assert np.abs(quats_to_mats(q) - np.array([quat_to_mat(x) for x in q])).max() < 1e-15


def test_chart_v_record_is_the_chart():
    """The record is v of eq. 1 (rest: v = 0), not arcsin of another matrix entry."""
    assert shell_chart(np.eye(3))[1] == pytest.approx(0.0, abs=1e-15)
    assert shell_chart(shell_rotation(0.3, -1.1, 0.4))[1] == pytest.approx(-1.1, rel=1e-12)


RICHARDSON_METRICS = [(sc, m) for sc in ("turning", "free_swing") for m in
                      ("shell_angvel_max_abs_rad_s", "cart_relrate_max_abs_rad_s", "shell_orientation_max_rad",
                       "cart_orientation_max_rad")] + [
    ("turning", "track_8s_max_abs_m"), ("free_swing", "track_max_abs_m"), ("free_swing", "energy_rel_drift_mujoco"),
    ("straight", "shell_x_max_abs_m"), ("straight", "shell_angvel_max_abs_rad_s"), ("straight", "cart_pitch_max_abs_rad")]


@pytest.mark.parametrize("scenario,metric", RICHARDSON_METRICS)
def test_richardson_records_judged(result, scenario, metric):
    c = _case(result, scenario, metric, RICHARDSON)
    assert c.tolerance is not None and c.passed and "0.1 x" in c.note


class _WrongInertia(Sphericle):
    """The Sphericle with the analytic model's I_ux 5 % low (the twin reads the MJCF unchanged)."""

    def load(self, mjcf):
        p = super().load(mjcf)
        ix, iy, iz = p.cart_inertia
        return p.replace(cart_inertia=(0.95 * ix, iy, iz))


def test_richardson_detects_five_percent_inertia_error():
    """A 5 % error in I_ux, at the edge of the step-doubling records' blind band (only the shell
    rate's sees it, barely), is detected sharply by the Richardson records of the turning run and
    of the free swing."""
    res = harness.run(_WrongInertia(), scenarios=["turning", "free_swing"], quick=True, checks=False)
    recs = res.scenarios["turning"].records
    raw = {r.metric: r for r in recs if r.candidate == "mujoco" and r.tolerance is not None and not r.premise}
    rich = {r.metric: r for r in recs if r.candidate == RICHARDSON}
    key = "shell_angvel_max_abs_rad_s"
    assert len(raw) > 3 and all(r.passed for m, r in raw.items() if m != key)   # the blind band
    ratio = lambda r: r.value / r.tolerance  # noqa: E731
    assert ratio(rich[key]) > 2 and ratio(rich[key]) > 2 * ratio(raw[key])
    recs = res.scenarios["free_swing"].records
    rich = {r.metric: r for r in recs if r.candidate == RICHARDSON and r.reference == "analytic:dynamic"}
    assert len(rich) == 5 and all(r.value > 50 * r.tolerance for r in rich.values())


def test_errata_verdicts(result):
    by_item = {r.item: r.verdict for r in result.checks.errata}
    for k in ("M-bar M11", "M-bar M33", "gravity n''", "N N1(1,3)", "N N2(1,3)", "linearized A (12x12)",
              "linearized B", "rank [B AB ... A^11 B]", "eq. 18 controllable / observable"):
        assert by_item[k] == "agrees", k
    for k in ("M-bar: cart inertia", "N_i(j,j) (squared terms)", "eq. 3 g1, 4th entry (v')",
              "F-bar sign of u_f", "xi_4 of eq. 18", "eq. 18 A33 (friction)", "eq. 18 B3"):
        assert by_item[k] == "erratum", k
    assert all(r.verdict in ("agrees", "ocr-noise", "erratum") for r in result.checks.errata)
    assert len(result.checks.errata) == 51


def test_figures_written(result, written, section, report_dir):
    assert len(written) == 5
    for f in written:
        assert f in section.prose
        assert (report_dir / f).stat().st_size > 10_000
    assert result.wall_s < 30.0


def test_section_prose_and_headlines(result, section):
    """Prose without case tables or workplace paths; one headline per scenario, with its anchor."""
    assert "| scenario | reference |" not in section.prose and "Errata" not in section.prose
    assert "/work" not in section.prose and "/tmp" not in section.prose and "../shared" not in section.prose
    assert "Camicia" in section.prose and "models_xml/sphericle.xml" in section.prose
    heads = {h.scenario: h for h in section.headlines}
    assert set(heads) == {"straight", "turning", "kinematic", "free_swing"}
    assert heads["turning"].value == _case(result, "turning", "track_max_abs_m").value
    assert heads["turning"].unit == "m" and heads["turning"].tolerance == 1e-4 and heads["turning"].met
    assert all(h.whole_run and h.anchor_kind == "aim" and h.reason and h.margin < 1 for h in heads.values())
    assert "issue" not in section.prose
    assert all(h.system == "sphericle" and np.isfinite(h.value) and h.anchor for h in heads.values())


def test_parameters_come_from_the_mjcf(tmp_path, params):
    """A variant MJCF (heavier cart, other COM offset and inertia) is followed by the
    analytic side; the default parameters would not match it."""
    text = (XML.replace('<inertial pos="0 0 -0.10" mass="2.0" diaginertia="0.0030 0.0049 0.0067"/>',
                        '<inertial pos="0 0 -0.12" mass="3.0" diaginertia="0.0040 0.0060 0.0050"/>')
            .replace('mass="1.0" diaginertia="0.015 0.015 0.015"', 'mass="1.5" diaginertia="0.0225 0.0225 0.0225"'))
    assert text != XML
    path = str(_write(tmp_path, text, "variant.xml"))
    pv = SYSTEM.load(path)
    assert pv.cart_mass == 3.0 and pv.com_offset == pytest.approx(0.03) and pv.shell_mass == 1.5
    sc = SYSTEM.scenarios(pv)["turning"]
    sc = dataclasses.replace(sc, t_final=3.0, initial={})          # 3 s of the turning input from rest
    m = sides.run_mujoco(path, pv, sc)
    good = sides.run_dynamic(path, pv, sc)
    wrong = sides.run_dynamic(path, params, sc)
    err_good = np.hypot(*(good["xy"] - m["xy"]).T).max()
    err_wrong = np.hypot(*(wrong["xy"] - m["xy"]).T).max()
    # 3 s of the turning input: first-order error c dt with c <~ 1 m/s -> 1e-4 m
    assert err_good < 1e-4
    assert err_wrong > 100 * err_good


def test_registry_interface(tmp_path):
    assert SYSTEM.required_names["body"] == ("shell", "cart")
    assert get_system("sphericle") is SYSTEM and recognise(DEFAULT_MODEL) == "sphericle"
    SYSTEM.load(DEFAULT_MODEL)
    bad = _write(tmp_path, XML.replace('name="drive_turn"', 'name="turn"'))
    with pytest.raises(ModelError, match="drive_turn"):
        SYSTEM.load(bad)
    res = harness.run(SYSTEM, scenarios=["turning"], quick=True, checks=False)
    recs = res.records
    assert not any("dt" in r.candidate or "printed N" in r.reference for r in recs)
    assert recs and all(r.passed for r in recs)
    with pytest.raises(UsageError, match="has no scenario 'backflip'"):
        harness.run(SYSTEM, scenarios=["backflip"])


def test_feedback_law_feeds_both_sides():
    """A feedback law (core DiscretePI on the shell's rate w_sy) is evaluated on each side's own
    state at the hold instants; the two input sequences agree as the states do."""
    def pi(sc):
        return dataclasses.replace(sc, t_final=1.0, law=partial(
            DiscretePI, target=2.0, kp=0.2, ki=0.2, period=0.01, observable="w_sy", output="drive_forward",
            sign=1.0))
    res = harness.run(SYSTEM, scenarios=["straight"], quick=True, checks=False, law=pi)
    runs = res.scenarios["straight"].runs
    assert set(runs) == {"mujoco", "mujoco(2dt)", "analytic:dynamic"}        # no open-loop linear model
    u_a, u_m = runs["analytic:dynamic"].inputs["drive_forward"], runs["mujoco"].inputs["drive_forward"]
    assert u_a[0] == u_m[0] == pytest.approx(0.2 * 2.0 + 0.2 * 2.0 * 0.01) and 0 < np.abs(u_a - u_m).max() < 1e-5
    assert np.all(runs["analytic:dynamic"].inputs["drive_turn"] == 0.0)     # an undriven channel is 0
    assert all(r.verdict in ("ok", "info") for r in res.records)


def test_input_outside_ctrlrange_refused():
    def too_strong(sc):
        return dataclasses.replace(sc, law=partial(OpenLoop, {"drive_forward": Step(10.0), "drive_turn": Zero()}, 0.01))
    with pytest.raises(SimulationError, match="ctrlrange"):
        harness.run(SYSTEM, scenarios=["straight"], quick=True, checks=False, law=too_strong)




def test_animation_of_the_turning_run(result):
    """The clip's data: the twin's qpos, the analytic run put into the same model (only the cart
    ghosted), the track difference, a camera on the shell; one frame renders."""
    assert SYSTEM.animated_scenario == "turning"
    spec = SYSTEM.animation(result, "turning")
    runs = result.scenarios["turning"].runs
    ref, tw = runs[sides.ANALYTIC], runs[sides.MUJOCO]
    idx = np.searchsorted(ref.time, spec.times)
    assert 250 <= len(spec.times) <= 350 and np.allclose(ref.time[idx], spec.times)
    assert np.array_equal(spec.twin_qpos, tw["qpos"][idx])
    back = np.array([twin.state_from(q, np.zeros(9))[:10] for q in spec.ghost_qpos])
    assert np.abs(back[:, :2] - ref["xy"][idx]).max() < 1e-15
    assert np.abs(np.abs(np.sum(back[:, 6:10] * ref["cart_quat"][idx], 1)) - 1).max() < 1e-12
    assert np.array_equal(spec.difference, np.hypot(*(tw["xy"][idx] - ref["xy"][idx]).T))
    assert spec.options["ghost_bodies"] == ("cart",) and callable(spec.options["camera"])
    assert np.allclose(spec.options["camera"](spec.twin_qpos[-1])["lookat"][:2], tw["xy"][idx[-1]], atol=1e-12)
    from crossval.core.animate import FrameRenderer
    with FrameRenderer(spec.model, width=240, height=180, **spec.options) as fr:
        rgb = fr.render(spec.twin_qpos[0], spec.ghost_qpos[0]).copy()
        cart = fr.ghost_mask(spec.twin_qpos[0])          # where the twin's own cart is
    assert rgb.shape == (180, 240, 3) and rgb.std() > 5
    # the first frame: the ghost coincides with the twin's cart, and its outline shows on it
    colour = np.round(np.asarray(spec.options["ghost_rgba"][:3]) * 255)
    ghost = np.abs(rgb.astype(int) - colour).max(-1) <= 3
    assert ghost.sum() > 30 and (ghost & cart).sum() > 10


def test_every_judged_max_record_is_held_against_what_it_bounds(result):
    """Each judged "max" comparison of a position, rate or orientation carries the magnitude of
    what it bounds (the reference's motion), far above its tolerance; the same record with a
    tolerance at that magnitude fails, saying so. The energy drifts, which should stay zero,
    have none."""
    unscaled = set()
    for name, res in result.scenarios.items():
        for c in SYSTEM.comparisons(result.params, res.scenario, res.runs):
            if c.tolerance.limit is None or c.tolerance.bound != "max":
                continue
            if c.scale is None:
                unscaled.add(c.metric)
                continue
            scale = c.scale(res.runs)
            assert np.isfinite(scale) and scale > 10 * c.tolerance.limit, (name, c.metric, scale)
            loose = dataclasses.replace(c, tolerance=dataclasses.replace(c.tolerance, limit=scale))
            (rec,) = harness.judge_all(SYSTEM, name, [loose], res.runs)
            assert not rec.passed and "not below the quantity it bounds" in rec.note
    assert unscaled <= {"energy_rel_drift_analytic", "energy_rel_drift_mujoco"}, sorted(unscaled)
