"""The judged pairs of one scenario: MuJoCo against model 1, model 1 against model 2, the rolling
rules, the window, the lift-off bracket and the traction sensitivity; and the premises.

Every record is computed over the comparison window of :mod:`.window` (nothing past its end is
judged). Normal force (``normal_force_max_rel_ratio``): both sides' 1 ms impulse means (force
vector averaged over the period, projected on the normal at the period's end) through the same
low-pass (:func:`lowpass`), compared where N > m g / 2.

``quick`` runs (no ``model2`` side) leave out the model-1/model-2 records and the outline-rule
model; the window and the lift-off bracket then come from model 1's forces and the lift-off
records are labelled ``model1``.
"""
from __future__ import annotations

import numpy as np

from crossval.core.contract import Comparison
from crossval.core.metrics import motion
from crossval.core.records import Tolerance

from . import scenarios as S
from .window import Events, events, sustained_mask

INFO = "informational"


def moving_average(x, n):
    """Centred moving average of ``n`` samples; NaN where the box leaves the data."""
    k = np.ones(n) / n
    y = np.convolve(x, k, mode="same")
    h = n // 2
    y[:h], y[-h:] = np.nan, np.nan
    return y


def lowpass(x):
    """The normal-force filter applied identically to both sides (FORCE_PASSES x FORCE_BOX); NaN at the ends."""
    y = np.asarray(x, float)
    for _ in range(S.FORCE_PASSES):
        y = moving_average(y, S.FORCE_BOX)
    return y


class _Records:
    """Collects comparisons whose values are computed once from the finished runs."""

    def __init__(self):
        self.out: list[Comparison] = []

    def add(self, ref, cand, metric, value, tol: Tolerance, premise: bool = False,
            scale: float | None = None):
        """``scale``: the magnitude of what a ``"max"`` tolerance bounds (:func:`motion` of the
        reference's observable): a tolerance not below it fails, saying so."""
        value = float(value)
        self.out.append(Comparison(ref, cand, metric, lambda runs, v=value: v, tol, premise=premise,
                                   scale=None if scale is None else (lambda runs, s=float(scale): s)))


def _within(tol: Tolerance, note: str) -> Tolerance:
    return Tolerance(tol.limit, f"{tol.reason}; {note}", tol.bound)


def comparisons(params, scenario, runs) -> list[Comparison]:
    """Every judged and informational record of a scenario (module docstring)."""
    ev = events(params, scenario, runs)
    rec = _Records()
    _agreement(rec, params, scenario, runs, ev)
    _forces(rec, params, runs, ev)
    _models(rec, runs, ev)
    _kinematics(rec, params, runs, ev)
    _window_records(rec, scenario, runs, ev)
    if scenario.judges_liftoff:
        _liftoff(rec, runs, ev)
    if np.isfinite(ev.t_slip_model):
        _traction(rec, params, ev)
    return rec.out


def _cut(traj, name, n):
    return np.asarray(traj[name])[:n]


def _agreement(rec, params, scenario, runs, ev: Events):
    o, n, w = params.outline, ev.n, ev.window
    m1, mj = runs["model1"], runs["mujoco"]
    note = f"window 0-{ev.t_window:.3f} s (rolling holds on both sides)"
    xz1, theta1 = _cut(m1, "ball_xz", n), _cut(m1, "theta", n)
    e_pos = np.linalg.norm(_cut(mj, "ball_xz", n) - xz1, axis=1)
    rec.add("model1", "mujoco", "ball_position_max_abs_m", e_pos[w].max(),
            _within(S.POSITION if scenario.keeps_contact else S.POSITION_LATE, note),
            scale=motion(xz1[w]))
    whole = f"whole run 0-{scenario.t_final:g} s, raw"
    rec.add("model1", "mujoco", "ball_position_whole_run_max_abs_m", e_pos.max(),
            _within(S.POSITION, whole) if scenario.keeps_contact else Tolerance(
                None, whole + "; the run is designed to lose contact, so past the loss the rolling model "
                "no longer describes it (the judged figure is the window's)"), scale=motion(xz1))
    rec.add("model1", "mujoco", "frame_angle_max_abs_rad",
            np.abs(_cut(mj, "theta", n) - theta1)[w].max(), _within(S.THETA, note),
            scale=motion(theta1[w]))
    ds = o.centre_path_arc_length(_cut(mj, "beta", n)) - o.centre_path_arc_length(_cut(m1, "beta", n))
    rec.add("model1", "mujoco", "outline_position_max_abs_m", np.abs(ds)[w].max(),
            Tolerance(None, "arc length of the ball-centre path; " + note))
    spin1 = _cut(m1, "spin", n)
    dspin = (_cut(mj, "spin", n) - spin1)[w]
    rec.add("model1", "mujoco", "ball_spin_rms_rad_s", float(np.sqrt(np.mean(dspin**2))),
            _within(S.SPIN_RMS, note), scale=motion(spin1[w], "rms"))
    rec.add("model1", "mujoco", "ball_spin_max_abs_rad_s", np.abs(dspin).max(),
            Tolerance(None, "max: single samples at crease bounces; " + note))


def _forces(rec, params, runs, ev: Events):
    n, w, mg, T = ev.n, ev.window, ev.mg, ev.time
    m1, mj = runs["model1"], runs["mujoco"]
    N1_inst = _cut(m1, "normal_force", n)
    Nm, N1 = lowpass(_cut(mj, "mean_normal_force", n)), lowpass(_cut(m1, "mean_normal_force", n))
    far = w & (N1_inst > 0.5 * mg) & np.isfinite(Nm)
    far[0] = False
    rel = np.abs(Nm - N1) / N1
    note = f"window 0-{ev.t_window:.3f} s (rolling holds on both sides)"
    # a relative error: a twin with no force at all would be off by 1
    rec.add("model1", "mujoco", "normal_force_max_rel_ratio", np.nanmax(rel[far]) if far.any() else np.nan,
            _within(S.FORCE_REL, note), scale=1.0)
    # past the window's vertex-hop end, up to where rolling would still hold: informational only
    past = (T > ev.t_window + 1e-12) & (T <= ev.t_rolling + 1e-12) & (N1_inst > 0.5 * mg) & np.isfinite(Nm)
    rec.add("model1", "mujoco", "normal_force_past_hop_onset_max_rel_ratio",
            np.nanmax(rel[past]) if past.any() else 0.0,
            Tolerance(None, f"not judged: the {int(past.sum())} samples after vertex-hop onset (N <= m v^2/rho', "
                            f"rho' = {params.vertex_arc_radius * 1e3:.3f} mm) up to {ev.t_rolling:.3f} s, where "
                            "the twin's ball hops over the capsule-chain vertices"))
    rec.add("model1", "mujoco", "hop_regime_samples_count", int(past.sum()),
            Tolerance(None, "samples cut from the window by the vertex-hop end"
                      + (f" (hop onset {ev.t_hop:.3f} s)" if np.isfinite(ev.t_hop) else "")))
    Nb, N1b = moving_average(_cut(mj, "mean_normal_force", n), 11), moving_average(_cut(m1, "mean_normal_force", n), 11)
    ok = w & (N1_inst > 0.5 * mg) & np.isfinite(Nb)
    ok[0] = False
    rec.add("model1", "mujoco", "normal_force_box10ms_max_rel_ratio",
            (np.abs(Nb - N1b)[ok] / N1b[ok]).max() if ok.any() else np.nan,
            Tolerance(None, "the former protocol (one 11-sample box, whole window): passes MuJoCo's velocity jitter"))
    mean = np.abs(_cut(mj, "mean_normal_force", n) - _cut(m1, "mean_normal_force", n))[far] / N1_inst[far]
    rec.add("model1", "mujoco", "normal_force_period_mean_max_rel_ratio", mean.max() if mean.size else np.nan,
            Tolerance(None, "1 ms impulse means, unfiltered: crease impacts of the polyline"))
    raw = np.abs(_cut(mj, "normal_force", n) - N1_inst)[far] / N1_inst[far]
    rec.add("model1", "mujoco", "normal_force_raw_max_rel_ratio", raw.max() if raw.size else np.nan,
            Tolerance(None, "instantaneous (last step of the period); " + note))
    every = (N1_inst > 0.5 * mg) & (T < ev.t_N0)       # the rolling model ends where its N reaches 0
    every[0] = False
    raw_all = np.abs(_cut(mj, "normal_force", n) - N1_inst)[every] / N1_inst[every]
    rec.add("model1", "mujoco", "normal_force_whole_run_raw_max_rel_ratio",
            raw_all.max() if raw_all.size else np.nan,
            Tolerance(None, f"whole run 0-{T[-1]:.3g} s, raw (instantaneous, last step of each period, no filter), "
                            "where model 1's N > m g/2 (well away from zero) before its first N = 0: the headline holds it against our "
                            "1 % aim; the MuJoCo twin's force carries the capsule chain's crease impacts"))
    rec.add("model1", "mujoco", "contact_gap_samples_count", int(np.sum(_cut(mj, "n_contacts", n)[w] == 0)),
            Tolerance(None, "samples without any ball contact inside the window (crease bounces)"))


def _models(rec, runs, ev: Events):
    """Model 1 against model 2, before the model's own validity end (full mode only)."""
    if "model2" not in runs:
        return
    n = ev.n
    wm = ev.time <= ev.t_model_end
    m1, m2 = runs["model1"], runs["model2"]
    xz1, N1 = _cut(m1, "ball_xz", n), _cut(m1, "normal_force", n)
    rec.add("model1", "model2", "ball_position_max_abs_m",
            np.linalg.norm(_cut(m2, "ball_xz", n) - xz1, axis=1)[wm].max(), S.MODELS_M,
            scale=motion(xz1[wm]))
    rec.add("model1", "model2", "normal_force_max_abs_N",
            np.abs(ev.N - N1)[wm].max(), S.MODELS_N, scale=motion(N1[wm]))
    rec.add("model2", "model2", "constraint_drift_max_abs_m",
            np.abs(_cut(m2, "constraint_drift", n)[wm, :2]).max(), S.DRIFT)


def _kinematics(rec, params, runs, ev: Events):
    o, n, w = params.outline, ev.n, ev.window
    mj = runs["mujoco"]
    slip = _cut(mj, "slip", n)
    rec.add("model1", "mujoco", "slip_velocity_max_abs_m_s", np.abs(slip)[w].max(),
            Tolerance(None, "MuJoCo soft-friction creep at the contact, along the outline"))
    rec.add("model1", "mujoco", "creep_distance_m", float(np.sum(np.abs(slip[w])) * S.PERIOD),
            Tolerance(None, "integral of |slip| over the window (sampled each period)"))
    rec.add("model1", "mujoco", "offset_error_max_abs_m", np.abs(_cut(mj, "offset", n) - params.rho)[w].max(),
            Tolerance(None, "ball-centre distance from the outline minus rho: penetration + chord ripple"))
    # rolling rule on MuJoCo's own kinematics
    beta, beta_dot, thd = _cut(mj, "beta", n), _cut(mj, "beta_dot", n), _cut(mj, "theta_dot", n)
    rule_c = thd + o.centre_path_speed(beta) * beta_dot / params.rho
    rule_o = thd + o.outline_speed(beta) * beta_dot / params.rho
    spin = _cut(mj, "spin", n)
    rms = lambda x: float(np.sqrt(np.mean(x[w] ** 2)))  # noqa: E731
    rec.add("rule:centre-path", "mujoco", "spin_rule_rms_rad_s", rms(spin - rule_c), S.RULE,
            scale=motion(rule_c[w], "rms"))
    rec.add("rule:outline", "mujoco", "spin_rule_rms_rad_s", rms(spin - rule_o), S.WRONG_RULE)
    if "model1:outline-rule" in runs:
        wrong = _cut(runs["model1:outline-rule"], "ball_xz", n)
        rec.add("model1:outline-rule", "mujoco", "ball_position_max_abs_m",
                np.linalg.norm(_cut(mj, "ball_xz", n) - wrong, axis=1)[w].max(), S.WRONG_MODEL)


def _window_records(rec, scenario, runs, ev: Events):
    """The window length (a lower bound: it cannot shrink silently) and the contact after hop onset."""
    full = ev.t_model_end > scenario.aim
    need = scenario.aim if full else S.WINDOW_MIN_FRACTION * ev.t_model_end
    rec.add("model1", "mujoco", "window_end_s", ev.t_window, S.window_tolerance(
        need, f"ended by: {ev.window_limit}; model valid until {ev.t_model_end:.3f} s, MuJoCo rolling until "
              f"{ev.t_mj_end:.3f} s, vertex hops from {ev.t_hop:.3f} s; required: "
              + ("the aim window" if full else f"{S.WINDOW_MIN_FRACTION:g} x the model's validity end")))
    # how often the twin's ball touches the plates once the vertex hops start (until MuJoCo's lift-off)
    T = ev.time
    hop_on = (T >= ev.t_hop) & (T < min(ev.t_liftoff_mj, T[-1] + 1.0))
    nc = _cut(runs["mujoco"], "n_contacts", ev.n)
    rec.add("model1", "mujoco", "contact_fraction_after_hop_onset_ratio",
            float(np.mean(nc[hop_on] > 0)) if hop_on.any() else 1.0,
            Tolerance(None, f"fraction of the {int(hop_on.sum())} samples from vertex-hop onset to MuJoCo lift-off "
                            "with any ball contact: past hop onset the twin's ball flies between vertices, so its "
                            "lift-off time is set by the capsule chain as much as by the dynamics and is resolved "
                            "only to the bracket below"))


def _liftoff(rec, runs, ev: Events):
    """MuJoCo's lift-off against the slip onset (zero lateral friction) and the sliding phase's N = 0."""
    ref = ev.force_source
    lo, hi = ev.t_slip_model - S.LIFTOFF_MARGIN_S, ev.t_slide_N0 + S.LIFTOFF_MARGIN_S
    rec.add(ref, "mujoco", "liftoff_after_slip_onset_s", ev.t_liftoff_mj - lo, Tolerance(
        S.LIFTOFF.limit, S.LIFTOFF.reason + f"; MuJoCo lift-off {ev.t_liftoff_mj:.3f} s, {ref} slip onset "
        f"with zero lateral friction (|T| = mu R/rho N) {ev.t_slip_model:.3f} s", "min"))
    slide = runs.get("sliding")
    ok_sign = slide is not None and slide.meta.get("started") and slide.meta["slip_sign_ok"]
    rec.add(ref, "mujoco", "liftoff_before_sliding_normal_zero_s", hi - ev.t_liftoff_mj if ok_sign else np.nan,
            Tolerance(S.LIFTOFF.limit, S.LIFTOFF.reason + f"; sliding phase ({ref}'s state at that onset, "
                      f"kinetic friction mu R/rho N): N = 0 at {ev.t_slide_N0:.3f} s (rolling model: "
                      f"{ev.t_N0:.3f} s)", "min"))
    rec.add(ref, "mujoco", "liftoff_time_difference_s", abs(ev.t_liftoff_mj - ev.t_slide_N0),
            Tolerance(None, "MuJoCo lift-off against the sliding phase's N = 0; the twin's ball already flies "
                            "between vertices part of the time (contact_fraction_after_hop_onset_ratio)"))


def _traction(rec, params, ev: Events):
    """Sensitivity of the predicted slip onset to the lateral friction of the wedge (a modelling choice)."""
    ref = ev.force_source
    rec.add("traction:zero-lateral-friction", ref, "slip_onset_s", ev.t_slip_model, Tolerance(
        None, f"|T| = mu R/rho N (mu R/rho = {params.traction_limit:.3f}): the model's choice of zero lateral friction "
              "at the two inclined contacts (the lateral component is statically indeterminate)"))
    rigid = params.rigid_body_traction_limit
    why = (f"|T|/N = {rigid:.3f}, the rigid-body bound mu R/rho / sqrt(1 - (mu d/rho)^2) for mu = "
           f"{params.friction:g} < rho/d = {params.jam_friction:.3f}" if np.isfinite(rigid) else
           f"no rigid-body bound: mu = {params.friction:g} >= rho/d = {params.jam_friction:.3f}, the wedge "
           f"jams, so statics lets rolling last until the rolling model's N = 0 (this value)")
    rec.add("traction:rigid-body-bound", ref, "slip_onset_s", ev.t_slip_rigid, Tolerance(None, why))
    rec.add("traction:rigid-body-bound", ref, "slip_onset_spread_s", ev.t_slip_rigid - ev.t_slip_model,
            Tolerance(None, "how much later the predicted slip onset is with the largest traction statics "
                            "admits than with zero lateral friction"))


def premises(params, scenario, runs) -> list[Comparison]:
    """The rolling model's premises on the premise window (:mod:`.window`): contact kept, friction
    within the cone (zero lateral friction), and the twin rolling without slip or lost contact."""
    ev = events(params, scenario, runs)
    pw = ev.premise_window
    rec = _Records()
    where = (f"premise window 0-{ev.t_premise:.3f} s ("
             + ("aim window and vertex-hop onset" if scenario.keeps_contact else
                "designed to lose contact: judged only before the model's force/traction margin, which "
                "precedes the predicted loss") + ")")
    ratio = np.where(ev.N > 0, np.abs(ev.T) / np.where(ev.N > 0, params.traction_limit * ev.N, 1.0), np.inf)
    rec.add("scenario_premise", ev.force_source, "normal_force_min_over_weight_ratio", (ev.N[pw] / ev.mg).min(),
            Tolerance(0.1, "contact kept: the model's normal force stays above its validity threshold "
                           "0.1 m g; " + where, "min"), premise=True)
    rec.add("scenario_premise", ev.force_source, "traction_over_limit_max_ratio", ratio[pw].max(),
            Tolerance(1.0, "friction within the cone: |T| < mu R/rho N (zero lateral friction; "
                           "statically indeterminate, see the traction records); " + where), premise=True)
    n = ev.n
    mj = runs["mujoco"]
    lost = sustained_mask(_cut(mj, "n_contacts", n) == 0)
    slipping = sustained_mask(np.abs(_cut(mj, "slip", n)) >= S.SLIP_LIMIT)
    rec.add("scenario_premise", "mujoco", "sustained_contact_loss_samples_count", int(lost[pw].sum()),
            Tolerance(0, f"contact kept in the twin: no {S.SUSTAINED} ms without ball contact (single-sample gaps "
                         "are crease bounces, counted in contact_gap_samples_count); " + where), premise=True)
    rec.add("scenario_premise", "mujoco", "sustained_slip_samples_count", int(slipping[pw].sum()),
            Tolerance(0, f"rolling without slip in the twin: no {S.SUSTAINED} ms with |slip| >= "
                         f"{S.SLIP_LIMIT:g} m/s; " + where), premise=True)
    return rec.out
