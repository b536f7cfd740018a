"""Butterfly robot: the harness's runs: agreement thresholds, premises, the window, the
traction modelling choice, figures, report section and animation, the corrected 5.24-5.25
erratum (geometry and bad input: ``test_butterfly_mjcf.py``; the derivation and its backends:
``test_butterfly_derivation.py``).

Public contract only: ``SYSTEM``, :func:`crossval.core.harness.run` and the public functions of
``analytic/butterfly`` and ``crossval/systems/butterfly``.
Run alone with ``.venv/bin/pytest tests/test_butterfly*.py -q -p no:cacheprovider``.
"""
from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import mujoco
import numpy as np
import pytest

from crossval.core import harness
from crossval.core.mjcf import load_model
from crossval.systems import get_system
from crossval.systems.butterfly import SYSTEM, build_mjcf
from crossval.systems.butterfly import scenarios as SC
from crossval.systems.butterfly.comparisons import lowpass, moving_average
from crossval.systems.butterfly.mjcf_geometry import capsule_axes
from crossval.systems.butterfly.window import events


from butterfly_common import RHO, SCENARIOS, XML  # noqa: E402


@pytest.fixture(scope="module")
def result():
    """All three scenarios and the checks once (two forked workers), shared by the agreement tests."""
    return harness.run(SYSTEM, jobs=2, checks=True)


@pytest.fixture(scope="module")
def params(result):
    """The bundled model's parameters, as ``SYSTEM.load`` read them for the run."""
    return result.params


def _records(result, scenario):
    return {(c.reference, c.candidate, c.metric): c for c in result.scenarios[scenario].records}


def _events(result, scenario):
    res = result.scenarios[scenario]
    return events(result.params, res.scenario, res.runs)


# ------------------------------------------------------------------------------ agreement
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_models_agree_and_constraints_hold(result, scenario):
    r = _records(result, scenario)
    assert r[("model1", "model2", "ball_position_max_abs_m")].value < SC.MODELS_M.limit
    assert r[("model1", "model2", "normal_force_max_abs_N")].value < SC.MODELS_N.limit
    assert r[("model2", "model2", "constraint_drift_max_abs_m")].value < SC.DRIFT.limit


def test_pulse_meets_the_issue_aims(result):
    r = _records(result, "pulse")
    assert _events(result, "pulse").t_window == pytest.approx(1.5)        # contact held throughout
    assert r[("model1", "mujoco", "ball_position_max_abs_m")].value <= 2e-5
    assert r[("model1", "mujoco", "normal_force_max_rel_ratio")].value <= 0.01
    failed = [k for k, c in r.items() if not c.passed]
    assert not failed


def test_every_record_passes_and_has_its_reason(result):
    bad = [(r.scenario, r.reference, r.candidate, r.metric, r.value) for r in result.records if not r.passed]
    assert not bad and not result.outside
    assert all(r.note.strip() for r in result.records if r.tolerance is not None)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_rolling_rule_centre_path_not_outline(result, scenario):
    r = _records(result, scenario)
    good = r[("rule:centre-path", "mujoco", "spin_rule_rms_rad_s")].value
    wrong = r[("rule:outline", "mujoco", "spin_rule_rms_rad_s")].value
    assert wrong > SC.WRONG_RULE.limit
    assert wrong > 20 * good
    if scenario == "pulse":
        # dynamic confirmation: model 1 with the outline-arc-length term misses MuJoCo by millimetres
        right = r[("model1", "mujoco", "ball_position_max_abs_m")].value
        off = r[("model1:outline-rule", "mujoco", "ball_position_max_abs_m")].value
        assert off > 1e-3 and off > 100 * right


@pytest.mark.parametrize("scenario", ["pd_turn", "contact_loss"])
def test_late_scenarios_position_and_angle(result, scenario):
    r = _records(result, scenario)
    assert r[("model1", "mujoco", "ball_position_max_abs_m")].passed
    assert r[("model1", "mujoco", "frame_angle_max_abs_rad")].passed
    # comparison stops before model 2's contact loss, never after
    ev = _events(result, scenario)
    assert ev.t_window < ev.t_N0


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_normal_force_within_one_percent(result, scenario):
    """The issue's 1 % aim, in every scenario, with the shared low-pass, over the window that ends
    (for every record) at the onset of the vertex-hop regime.

    The former single 10 ms box stays reported (informational): in the late scenarios it fails
    the 1 % even on the shortened window because it samples MuJoCo's crease/vertex velocity jitter."""
    r = _records(result, scenario)
    ev = _events(result, scenario)
    c = r[("model1", "mujoco", "normal_force_max_rel_ratio")]
    assert c.passed and c.value < SC.FORCE_REL.limit
    box = r[("model1", "mujoco", "normal_force_box10ms_max_rel_ratio")].value
    past = r[("model1", "mujoco", "normal_force_past_hop_onset_max_rel_ratio")]
    hops = r[("model1", "mujoco", "hop_regime_samples_count")].value
    if scenario == "pulse":
        assert hops == 0 and c.value < 1e-3 and np.isinf(ev.t_hop)
    else:
        assert ev.window_limit.startswith("vertex-hop") and ev.t_window == ev.t_hop
        assert box > SC.FORCE_REL.limit                # the old protocol still fails the aim
        assert past.tolerance is None and past.value > c.value
        assert 0 < hops < 60                           # the hop regime: the last tens of ms of rolling
        m1 = result.scenarios[scenario].runs["model1"]
        p = result.params
        x = m1["state"][:ev.n]
        v = p.outline.centre_path_speed(x[:, 1]) * x[:, 3]
        ratio = p.ball_mass * v**2 / p.vertex_arc_radius / m1["normal_force"][:ev.n]
        span = (ev.time >= ev.t_hop) & (ev.time <= ev.t_rolling)
        assert np.all(ratio[span] >= 1) and np.all(ratio[ev.time < ev.t_hop] < 1)   # once hopping, it stays
        assert r[("model1", "mujoco", "contact_gap_samples_count")].value > 0


def _lost_contact_from(runs, t0):
    """The runs with MuJoCo's ball reported without contact from ``t0`` on (a synthetic lift-off)."""
    mj = runs["mujoco"]
    nc = np.where(mj.time >= t0, 0, mj["n_contacts"])
    return dict(runs, mujoco=dataclasses.replace(mj, diagnostics=dict(mj.diagnostics, n_contacts=nc)))


def _judged(result, scenario, runs):
    res = result.scenarios[scenario]
    cs = SYSTEM.comparisons(result.params, res.scenario, runs) + SYSTEM.premises(result.params, res.scenario, runs)
    return {(c.reference, c.candidate, c.metric): c for c in
            harness.judge_all(SYSTEM, scenario, cs, runs)}


#: judged "max" records whose quantity should stay zero (no motion to compare a tolerance with)
_STAYS_ZERO = {"constraint_drift_max_abs_m"}


def test_every_judged_max_record_is_held_against_what_it_bounds(result):
    """Each judged "max" comparison carries the magnitude of the quantity it bounds (the
    reference's motion; 1 for a relative error), far above its tolerance; the same record with
    a tolerance at that magnitude fails, saying so."""
    for scenario in SCENARIOS:
        res = result.scenarios[scenario]
        for c in SYSTEM.comparisons(result.params, res.scenario, res.runs):
            if c.tolerance.limit is None or c.tolerance.bound != "max" or c.metric in _STAYS_ZERO:
                continue
            assert c.scale is not None, (scenario, c.reference, c.candidate, c.metric)
            scale = c.scale(res.runs)
            assert np.isfinite(scale) and scale > 10 * c.tolerance.limit, (scenario, c.metric, scale)
            loose = dataclasses.replace(c, tolerance=dataclasses.replace(c.tolerance, limit=scale))
            (rec,) = harness.judge_all(SYSTEM, scenario, [loose], res.runs)
            assert not rec.passed and "not below the quantity it bounds" in rec.note


def test_window_length_is_judged(result):
    """The window cannot shrink silently: window_end_s is a judged lower bound."""
    full = {s: _records(result, s)[("model1", "mujoco", "window_end_s")] for s in SCENARIOS}
    assert full["pulse"].tolerance == pytest.approx(1.5) and full["pulse"].bound == "min"
    for s in ("pd_turn", "contact_loss"):
        assert full[s].tolerance == pytest.approx(SC.WINDOW_MIN_FRACTION * _events(result, s).t_model_end)
    assert all(c.passed for c in full.values())
    shrunk = _judged(result, "contact_loss", _lost_contact_from(result.scenarios["contact_loss"].runs, 0.05))
    assert shrunk[("model1", "mujoco", "window_end_s")].value == pytest.approx(0.05)
    assert shrunk[("model1", "mujoco", "window_end_s")].verdict == "fail"


def test_premises_are_judged_and_a_designed_loss_is_not_outside(result):
    """Contact kept, friction within the cone and rolling without slip are premise records; the
    scenarios designed to lose contact judge them only before the predicted loss."""
    keys = {("scenario_premise", src, m) for src in ("model2",) for m in
            ("normal_force_min_over_weight_ratio", "traction_over_limit_max_ratio")}
    keys |= {("scenario_premise", "mujoco", m) for m in
             ("sustained_contact_loss_samples_count", "sustained_slip_samples_count")}
    for s in SCENARIOS:
        r = _records(result, s)
        assert keys <= set(r)
        assert all(r[k].premise and r[k].verdict == "ok" for k in keys)
        ev = _events(result, s)
        assert ev.t_premise == pytest.approx(ev.t_window)          # the bundled runs: the same window
    ev = _events(result, "contact_loss")
    assert ev.t_premise < ev.t_slip_model < ev.t_N0
    assert ev.t_liftoff_mj < 0.75                                   # it does lose contact, as designed
    # a twin that loses contact inside the premise window is outside the model, not a failure
    early = _judged(result, "pulse", _lost_contact_from(result.scenarios["pulse"].runs, 0.8))
    rec = early[("scenario_premise", "mujoco", "sustained_contact_loss_samples_count")]
    assert rec.verdict == "outside" and rec.value == pytest.approx(701)


def test_traction_limit_of_the_inclined_contacts(params, result):
    """|T| <= mu R/rho N: the in-plane normal force is 2 f_n rho/R, the friction along t up to 2 mu f_n."""
    assert params.traction_limit == pytest.approx(params.friction * 0.01655 / RHO, rel=1e-12)
    ev = _events(result, "contact_loss")
    i = np.searchsorted(ev.time, ev.t_slip_model)
    assert abs(ev.T[i]) / ev.N[i] >= params.traction_limit
    assert abs(ev.T[i - 1]) / ev.N[i - 1] < params.traction_limit


def test_slip_onset_sensitivity_to_the_lateral_friction(params, result):
    """The onset is a modelling choice: with mu = 1 >= rho/d there is no rigid-body bound, so the
    latest onset is the rolling model's N = 0; the records state both and their spread."""
    for s in ("pd_turn", "contact_loss"):
        r, ev = _records(result, s), _events(result, s)
        zero = r[("traction:zero-lateral-friction", "model2", "slip_onset_s")]
        rigid = r[("traction:rigid-body-bound", "model2", "slip_onset_s")]
        assert zero.value == ev.t_slip_model and rigid.value == ev.t_N0 and "jams" in rigid.note
        assert r[("traction:rigid-body-bound", "model2", "slip_onset_spread_s")].value == pytest.approx(
            ev.t_N0 - ev.t_slip_model)
    assert _records(result, "contact_loss")[("traction:zero-lateral-friction", "model2", "slip_onset_s")].value \
        == pytest.approx(0.569)
    assert not any(k[0].startswith("traction:") for k in _records(result, "pulse"))   # never reaches it


def test_force_lowpass_response():
    """The shared low-pass: unity at DC, passes the slow force dynamics, rejects the piece-crossing
    band (250-640 Hz) two orders of magnitude better than the former 11-sample box."""
    t = np.arange(0, 0.4, 1e-3)
    mid = slice(20, -20)

    def gain(f):
        x = np.cos(2 * np.pi * f * t)
        return np.abs(lowpass(x)[mid]).max()

    assert np.allclose(lowpass(np.full(t.size, 0.7))[mid], 0.7, rtol=1e-14, atol=0)
    assert gain(2.0) > 0.99                                  # the scenarios' force changes: < 10 Hz
    assert 0.68 < gain(46.0) < 0.73                          # -3 dB at 46 Hz (the old box: 40 Hz)
    for f in (250.0, 333.3, 500.0):
        assert gain(f) < 0.01
    box = np.abs(moving_average(np.cos(2 * np.pi * 500.0 * t), 11)[mid]).max()
    assert box > 0.09                                        # 1/11 at the Nyquist frequency


def test_vertex_arc_radius_from_the_chain(params):
    """rho' = rho (1 + r_e/R) equals the in-plane distance of a ball touching a capsule end."""
    _, _, w = capsule_axes(load_model(XML), params)
    R, re = params.ball_radius, params.edge_radius
    assert params.vertex_arc_radius == pytest.approx(np.sqrt((R + re) ** 2 - w * w), rel=1e-12)
    assert params.vertex_arc_radius == pytest.approx(RHO * (1 + 5e-4 / 0.01655), rel=1e-9)


def test_quick_mode_is_a_subset_with_the_same_values(result):
    """quick=True: model 1 and MuJoCo only; the shared records carry the same numbers."""
    run = harness.run(SYSTEM, scenarios=["contact_loss"], quick=True, checks=True)
    quick = {(c.reference, c.candidate, c.metric): c for c in run.records}
    full = _records(result, "contact_loss")
    geometry = {k for k in quick if k[0] == "exact_centre_path"}
    assert {k[2] for k in geometry} == {"centre_locus_ripple_max_abs_m", "centre_locus_ripple_concave_max_abs_m"}
    model1_labelled = {k for k in quick if k[1] == "model1" or "liftoff" in k[2]}
    assert {k for k in quick if k not in model1_labelled} - geometry < set(full)
    assert not any("model2" in (k[0], k[1]) for k in quick)
    assert set(run.scenarios["contact_loss"].runs) == {"model1", "mujoco", "sliding"}
    assert all(c.passed for c in quick.values())
    for k in ("ball_position_max_abs_m", "normal_force_max_rel_ratio", "ball_spin_rms_rad_s"):
        assert quick[("model1", "mujoco", k)].value == pytest.approx(full[("model1", "mujoco", k)].value,
                                                                     rel=1e-9)
    # the lift-off bracket from model 1's forces instead of model 2's multipliers
    assert quick[("model1", "mujoco", "liftoff_time_difference_s")].value == pytest.approx(
        full[("model2", "mujoco", "liftoff_time_difference_s")].value, abs=1e-9)


def test_generator_reproduces_the_shipped_files():
    assert build_mjcf.render() == XML.read_text()
    for stem, kw in build_mjcf.VARIANTS.items():
        text = (build_mjcf.VARIANT_DIR / f"{stem}.xml").read_text()
        assert text == build_mjcf.render(**kw)
        assert "VARIANT:" in text.splitlines()[1]


def test_contact_loss_times(result):
    ev = _events(result, "contact_loss")
    assert 0.5 < ev.t_N0 < 0.7                       # model 2's normal force crosses zero
    assert ev.t_slip_model < ev.t_N0                 # friction saturates first
    # the sliding phase (kinetic friction mu R/rho N after the slip onset) reaches N = 0 earlier
    slide = result.scenarios["contact_loss"].runs["sliding"]
    assert ev.t_slip_model < ev.t_slide_N0 < ev.t_N0 and slide.meta["slip_sign_ok"]
    assert ev.t_slip_model - SC.LIFTOFF_MARGIN_S <= ev.t_liftoff_mj <= ev.t_slide_N0 + SC.LIFTOFF_MARGIN_S
    assert np.isinf(_events(result, "pulse").t_liftoff_mj)   # the pulse keeps the ball on
    assert not result.scenarios["pulse"].runs["sliding"].meta["started"]


def test_figures_and_errata(result, tmp_path, params):
    files = SYSTEM.figures(result, tmp_path)
    assert len(files) == 4
    for f in files:
        assert (tmp_path / f).stat().st_size > 10_000
    rows = result.checks.errata
    assert len(rows) == 8 and {e.verdict for e in rows} <= {"agrees", "ocr-noise", "erratum"}
    offset = next(e for e in rows if "offset constraint" in e.item)
    assert offset.verdict == "erratum" and "mm" in offset.evidence
    # issue 10: the corrected 5.24-5.25 row
    row = next(e for e in rows if "5.24-5.25" in e.item)
    assert row.verdict == "erratum" and "belongs at the contact point" in row.evidence
    assert "should be at the ball centre" not in row.evidence and "e_y x C" in row.derived
    for words in ("perpendicular to C", "inertial polar angle", "r stands where rho belongs", "5.26-5.27"):
        assert words in row.evidence
    splits = result.checks.data["velocity_splits"]
    assert max(splits["contact"], splits["centre"]) < 1e-15 and splits["mixed"] > 0.01


def test_measured_chord_ripple_matches_sagitta(params, result):
    """The capsule chain's ball-centre locus against the exact path (the checks' measurement at 8000
    angles): the measured ripple equals the chord sagitta L^2 kappa / 8 of the outline (L = |c'| h,
    h the vertex step, kappa the outline curvature): the locus is the rho' parallel of the polyline."""
    beta, ripple = result.checks.data["ripple"]
    geo = {r.metric: r.value for r in result.checks.records}
    assert geo["centre_locus_ripple_max_abs_m"] == np.abs(ripple).max()
    o = params.outline
    concave = o.dnormal_angle(beta) < 0
    # vertices on the exact curve: locus inside on convex lobes, outside in the dips
    assert ripple[~concave].max() < 1e-12 and ripple[concave].min() > -1e-10
    h = np.where(o.dnormal_angle(beta - 0.05) * o.dnormal_angle(beta + 0.05) < 0, 2e-3,
                 np.where(concave, 2e-3, 4e-3))
    sag = (o.outline_speed(beta) * h) ** 2 * np.abs(o.curvature(beta)) / 8
    lobes = ~concave & (np.abs(np.abs(beta) - np.pi / 2) < 0.5)
    assert np.abs(ripple[~concave]).max() == pytest.approx(sag[lobes].max(), rel=0.02)
    assert np.abs(ripple).max() < 2e-6


def test_report_section(result):
    """The section's prose and headlines (the case and errata tables are the core's)."""
    sec = SYSTEM.section(result)
    assert "| scenario | reference | candidate" not in sec.prose           # no case tables
    assert "/work" not in sec.prose and "/tmp" not in sec.prose and "models_xml/butterfly.xml" in sec.prose
    assert "zero lateral friction" in sec.prose and "no rigid-body bound" in sec.prose
    assert "0.569 s with zero lateral friction" in sec.prose
    assert [h.scenario for h in sec.headlines] == list(SCENARIOS)
    assert all(np.isfinite(h.value) and h.anchor.startswith("our aim") and h.anchor_kind == "aim"
               and h.whole_run and h.window_s == (0.0, result.scenarios[h.scenario].scenario.t_final)
               for h in sec.headlines)
    heads = {h.scenario: h for h in sec.headlines}
    pulse_pos = _records(result, "pulse")[("model1", "mujoco", "ball_position_whole_run_max_abs_m")]
    assert heads["pulse"].value == pulse_pos.value and heads["pulse"].met and pulse_pos.passed
    for name in ("pd_turn", "contact_loss"):      # the raw force misses the 1 % aim: shown, not hidden
        raw = _records(result, name)[("model1", "mujoco", "normal_force_whole_run_raw_max_rel_ratio")]
        assert heads[name].value == raw.value and heads[name].tolerance == SC.FORCE_REL.limit
        assert heads[name].met is False and heads[name].margin > 10 and f"{name}: " in sec.prose
    assert "misses" in sec.prose and "issue" not in sec.prose
    metrics = {(c.scenario, c.metric) for c in result.records}
    assert ("geometry", "centre_locus_ripple_max_abs_m") in metrics
    assert ("contact_loss", "liftoff_after_slip_onset_s") in metrics
    assert all(c.metric.endswith(("_m", "_rad", "_rad_s", "_m_s", "_N", "_s", "_ratio", "_count"))
               for c in result.records)
    # unjudged records are informational, judged ones pass
    cl, pulse = _records(result, "contact_loss"), _records(result, "pulse")
    assert cl[("model1", "mujoco", "hop_regime_samples_count")].verdict == "info"
    assert pulse[("model1", "mujoco", "ball_position_max_abs_m")].verdict == "ok"


def test_animation_spec(result):
    """The ghost is model 1 put into the twin's qpos (the capsules hidden by their group, the outline
    drawn as lines): both start at the same rest state, and stay within the agreement figures."""
    spec = SYSTEM.animation(result, SYSTEM.animated_scenario)
    assert spec.twin_qpos.shape == spec.ghost_qpos.shape == (len(spec.times), spec.model.nq)
    d = np.abs(spec.ghost_qpos - spec.twin_qpos)
    assert d[0].max() == 0.0                                   # both at rest in the upper dip
    assert d[:, 0].max() < SC.THETA.limit and d[:, 1:4].max() < SC.POSITION.limit
    assert d[:, 4:].max() < 2e-3                               # ball orientation: spin by the rolling rule
    assert spec.options["hide_geom_groups"] == (build_mjcf.EDGE_GROUP,) and spec.options["ghost_bodies"] == ("ball",)
    lines = spec.options["extra_lines"](mujoco.MjData(spec.model))
    assert len(lines) == 2 and all(ln.shape[1] == 3 for ln in lines)
    # the first frame: ghost and twin ball coincide, and the ghost's outline is seen on the twin
    from crossval.core.animate import FrameRenderer
    with FrameRenderer(spec.model, width=240, height=180, **spec.options) as fr:
        rgb = fr.render(spec.twin_qpos[0], spec.ghost_qpos[0]).copy()
        ball = fr.ghost_mask(spec.twin_qpos[0])
    colour = np.round(np.asarray(spec.options["ghost_rgba"][:3]) * 255)
    ghost = np.abs(rgb.astype(int) - colour).max(-1) <= 3
    near = ball.copy()
    for axis in (0, 1):
        for k in (-2, -1, 1, 2):
            near |= np.roll(ball, k, axis)
    assert ghost.sum() > 20 and (ghost & near).sum() == ghost.sum()


def test_user_input_by_actuator_name(result):
    """A user's input file may name the frame motor by actuator: the held pulse samples, given as such a
    file, reproduce the bundled pulse's model 1 run bit for bit."""
    from crossval.core.inputs import with_input
    from crossval.systems.butterfly.runs import run_model1
    pulse = result.scenarios["pulse"]
    u = pulse.runs["model1"].inputs["motor_torque"]
    times = pulse.scenario.hold_period * np.arange(len(u))
    user = with_input(pulse.scenario, times, u[:, None], ["frame_motor"], SYSTEM.actuator_channels)
    assert user.law().names == ("motor_torque",)
    np.testing.assert_array_equal(run_model1(result.params, user)["state"], pulse.runs["model1"]["state"])



def test_registry_and_contract(result):
    assert get_system("butterfly") is SYSTEM
    assert set(result.scenarios) == set(SCENARIOS)
    # every side is picklable (the harness runs them on forked processes)
    p = result.params
    for sc in SYSTEM.scenarios(p).values():
        for side in SYSTEM.sides(p, [XML], sc):
            pickle.dumps(side.run)


def test_warm_start_does_not_derive(result):
    """A fresh process on the warm cache (the harness run above filled it) prepares every side and
    runs models 1 and 2 without any derivation or code printing (sympy's cse and lambdify refuse)."""
    import subprocess
    import sys
    code = "\n".join([
        "import sympy",
        "def _no(*a, **k): raise AssertionError('sympy printing called on a warm cache')",
        "sympy.lambdify = sympy.cse = _no",
        "from analytic.butterfly import excess, reduced, simulate, symbolic",
        "from crossval.systems.butterfly import SYSTEM, runs",
        "p = SYSTEM.load(SYSTEM.model_paths()[0])",
        "simulate.prepare(p, ('centre', 'outline'), model2=True)",
        "sc = SYSTEM.scenarios(p)['contact_loss']",
        "runs.run_model1(p, sc); runs.run_model2(p, sc)",
        "misses = [f.cache_info().misses for f in (reduced.derive, excess.derive, symbolic.kinematics)]",
        "assert misses == [0, 0, 0], misses",
        "print('warm ok')"])
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0 and "warm ok" in done.stdout, done.stderr[-2000:]
