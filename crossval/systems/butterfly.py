"""Cross-validation of the butterfly robot: model 1 (reduced), model 2 (excess coordinates,
multipliers) and the MuJoCo twin ``models_xml/butterfly.xml``.

Scenarios (control period 1 ms, zero-order hold, see :mod:`analytic.butterfly.integrate`):

``pulse``         ball at rest in the upper dip, frame level; zero-impulse sine torque pulse
                  0.008 N m x 0.2 s; 1.6 s, the aim window is the first 1.5 s.
``pd_turn``       PD (poles at -20 1/s) tracks a minimum-jerk full turn of the frame in 4 s.
                  The ball does not stay on: compared while the rolling model is valid.
``contact_loss``  sin^2 torque pulse 0.02 N m x 0.3 s: model 2's normal force crosses zero;
                  MuJoCo's lift-off time is compared with model 2's.

Comparison window (every judged record): rolling holds with margin on both sides, i.e.
model 2's normal force N > m g / 2 and traction |T| < mu (R/rho) N / 2 (the two contacts are
tilted 49 deg out of the plane, so their friction carries up to mu R/rho times the in-plane
normal force, :attr:`~analytic.butterfly.params.Params.traction_limit`), MuJoCo has no
sustained (5 ms) loss of contact or slip above 1e-4 m/s, and the twin can follow the outline:
the window ends at the onset of the vertex-hop regime (N <= m v^2 / rho', the centripetal
demand of the capsule chain's vertex arcs, :attr:`~analytic.butterfly.params.Params.vertex_arc_radius`;
past it the chain, not the outline, sets the ball's path and force). Nothing is judged past the
first violation; the model's own validity end (N > 0.1 m g, |T| < mu R/rho N), N = 0 and
MuJoCo's lift-off are reported as times, the force past hop onset as an unjudged record, and
the window length itself is judged (``window_end_s``, a lower bound) so it cannot shrink
silently. Figures draw the rolling models only up to N = 0.

Normal force (judged record ``normal_force_max_rel_ratio``): both sides' 1 ms impulse means
(force vector averaged over the period, projected on the normal at the period's end) through
the same low-pass (four passes of a centred 5 ms moving average), compared where N > m g / 2.
Reasons and measurements: notes/butterfly.md, "normal force".

``quick=True`` (variants and sweeps) runs model 1 and MuJoCo only: the window and the
contact-loss times come from model 1's forces (model 2 equals them to 4e-8 N, tested in
full mode), and the records that need model 2 or the outline-rule integration are left out.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analytic.butterfly import excess, reduced, sliding
from analytic.butterfly.integrate import rk4_zoh
from analytic.butterfly.mjcf_geometry import centre_locus_ripple
from analytic.butterfly.params import Params
from analytic.butterfly.scenarios import MinimumJerkTurn, PDTracking, SinePulse, SineSquaredPulse
from analytic.butterfly.twin import Twin
from crossval.parallel import default_jobs, run_tasks
from crossval.records import CaseRecord, Erratum, ReportSection, judge

NAME = "butterfly"
DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "models_xml" / "butterfly.xml"
SCENARIOS = ("pulse", "pd_turn", "contact_loss")
REQUIRED_NAMES = {"body": ("frame", "ball"), "actuator": ("frame_motor",)}

PERIOD = 1e-3          # control period, s (10 MuJoCo steps of 1e-4 s)
SUBSTEPS = 2           # RK4 steps per period (h = 0.5 ms; h-halving changes < 1e-10 m)
FORCE_BOX = 5          # samples (5 ms) of the centred moving average, applied FORCE_PASSES times
FORCE_PASSES = 4       # to both sides' 1 ms impulse means (a near-Gaussian low-pass, 17 ms support).
                       # Why not one box (the former 11 samples): it telescopes to
                       # m [v(t + 5.5 ms) - v(t - 5.5 ms)] / 11 ms + m g, two instantaneous samples of
                       # MuJoCo's ball velocity, which carries the polyline's vertex/crease jitter
                       # (piece crossings at 270-640 Hz; 97 % of the force-difference power is
                       # above 150 Hz, its mean is 2e-5 of N). The box passes that band at up to
                       # 18 %; this filter at <= 0.94 %, with a wider passband (-3 dB at 46 Hz
                       # against 40 Hz), so it does not smooth the dynamics more. Measured in
                       # notes/butterfly.md.
SLIP_LIMIT = 1e-4      # m/s: MuJoCo "still rolling" threshold (creep while rolling is < 3e-5)

# ---- tolerances (each with its reason; see notes/butterfly.md for the measurements) --------
#: Ball position, MuJoCo vs model 1 (the issue's aim). Budget: first-order MuJoCo integrator
#: (dt-halving: 1.2e-5 -> 0.9e-5 m in ``pulse``), crease notches of the concave dips and soft-contact
#: dissipation at the creases (0.6 %/s of the oscillation energy), chord ripple 6.2e-7 m (measured).
TOL_POSITION_M = 2e-5
#: Ball position in ``pd_turn`` and ``contact_loss``, whose windows run towards the friction limit:
#: MuJoCo's soft friction creeps in proportion to the traction (creep distance reported as
#: ``creep_distance_m``, up to ~1e-5 m) on top of the 2e-5 m budget above.
TOL_POSITION_LATE_M = 5e-5
#: Frame angle: semi-implicit Euler's position lags by dt theta'/2 (dt = 1e-4 s, |theta'| <= 2.2 rad/s
#: in these scenarios -> 1.1e-4 rad), doubled for the ball's reaction torque error.
TOL_THETA_RAD = 2.5e-4
#: Ball spin, RMS: velocity errors ~ (dynamic rate ~10 1/s) x (position budget 2e-5 m) = 2e-4 m/s,
#: divided by rho = 0.0108 m. The max is reported, not judged: single samples at crease bounces.
TOL_SPIN_RMS_RAD_S = 0.02
#: Normal force (low-passed period means, both sides) while N > 0.5 m g: the issue's 1 % aim.
TOL_FORCE_REL = 0.01
#: Model 1 vs model 2: same integrator (RK4, h = 0.5 ms; h-halving changes the state by < 1e-10 m),
#: different ODEs (model 2 carries the Baumgarte term, alpha = 200 1/s), so they differ at the
#: truncation level: measured <= 1.3e-10 m, drift <= 1.1e-10 m; 1e-9 m = 10 x the truncation level.
TOL_MODELS_M = 1e-9
#: The multiplier sees the drift through the Baumgarte force m (alpha^2 e + 2 alpha e'):
#: 3e-3 kg x 4e4 1/s^2 x 1e-9 m = 1.2e-7 N at the position tolerance, plus the velocity term;
#: measured <= 4.3e-8 N. 1e-6 N = 3e-5 of m g.
TOL_MODELS_N = 1e-6
#: MuJoCo spin against the rolling rule with the ball-centre path arc length, evaluated on
#: MuJoCo's own trajectory (pure kinematics; creep 3e-5 m/s / rho ~ 3e-3 rad/s).
TOL_RULE_RAD_S = 0.01
#: The outline-arc-length rule must miss MuJoCo by far more (lower bound).
MIN_WRONG_RULE_RAD_S = 0.05
#: Lift-off: MuJoCo's time must lie between model 2's slip onset (|T| = mu R/rho N) and the
#: sliding phase's N = 0 (analytic/butterfly/sliding.py), widened by 10 ms (soft contact: the
#: contact force decays with solref's time constant while the ball separates by the penetration,
#: ~1e-7 m; and the twin's ball already flies between vertices part of the time).
LIFTOFF_MARGIN_S = 0.01
#: The comparison window must not shrink silently: it must cover the aim window when the model
#: rolls through it, else this fraction of the model's own validity (slip or N < 0.1 m g).
#: The twin's own limits (vertex hops, contact loss) may end it earlier only by the remainder.
WINDOW_MIN_FRACTION = 0.8


@dataclass
class Spec:
    name: str
    t_end: float
    t_aim: float
    make_input: callable = field(repr=False)


def _pulse(p):
    return dict(signal=SinePulse(0.008, 0.2))


def _pd(p):
    return dict(feedback=PDTracking.critically_damped(p.frame_inertia, 20.0, MinimumJerkTurn(2 * np.pi, 4.0)))


def _loss(p):
    return dict(signal=SineSquaredPulse(0.02, 0.3))


SPECS = {
    "pulse": Spec("pulse", 1.6, 1.5, _pulse),
    "pd_turn": Spec("pd_turn", 1.3, 1.3, _pd),
    "contact_loss": Spec("contact_loss", 0.75, 0.75, _loss),
}


def _moving_average(x, n):
    k = np.ones(n) / n
    y = np.convolve(x, k, mode="same")
    h = n // 2
    y[:h], y[-h:] = np.nan, np.nan
    return y


def _lowpass(x):
    """The normal-force filter applied identically to both sides (see FORCE_BOX); NaN at the ends."""
    y = np.asarray(x, float)
    for _ in range(FORCE_PASSES):
        y = _moving_average(y, FORCE_BOX)
    return y


def _first(mask, t):
    i = np.flatnonzero(mask)
    return float(t[i[0]]) if i.size else float("inf")


def simulate(name: str, model_path=None, quick: bool = False) -> dict:
    """Run one scenario on all three sides (``quick``: model 1 and MuJoCo only); returns a dict
    of trajectories and derived series."""
    spec = SPECS[name]
    path = Path(model_path) if model_path is not None else DEFAULT_MODEL
    t0 = time.perf_counter()
    twin = Twin(path)
    p = twin.params
    inp = spec.make_input(p)
    t_load = time.perf_counter() - t0

    t0 = time.perf_counter()
    f1 = reduced.make_rhs(p)
    T1, X1, U1 = rk4_zoh(f1, [0.0, 0.0, 0.0, 0.0], spec.t_end, PERIOD, SUBSTEPS, **inp)
    # the force MuJoCo reports at t_k was computed with the input of the period ending at t_k
    u_prev = np.concatenate([[U1[0]], U1[:-1]])
    o1 = reduced.outputs(p, T1, X1, u_prev)
    # period mean of the analytic force vector (trapezoid, input of that period), projected on
    # the normal at the period's end: the estimator applied to MuJoCo's impulse mean (twin.py)
    o1_start = reduced.outputs(p, T1, X1, U1)
    F_mean = o1["force_xz"].copy()
    F_mean[1:] = 0.5 * (o1_start["force_xz"][:-1] + o1["force_xz"][1:])
    o1["mean_normal_force"] = np.sum(F_mean * o1["normal_xz"], axis=1)

    wrong = None
    if name == "pulse" and not quick:
        # the other public rolling term (outline arc length), integrated the same way
        Tw, Xw, Uw = rk4_zoh(reduced.make_rhs(p, "outline"), [0.0, 0.0, 0.0, 0.0], spec.t_end, PERIOD,
                             SUBSTEPS, **inp)
        wrong = reduced.outputs(p, Tw, Xw, Uw, "outline")["ball_xz"]
    wall1 = time.perf_counter() - t0

    t0 = time.perf_counter()
    if quick:
        # model 1's forces stand in for model 2's multipliers (equal to 4e-8 N, full mode)
        X2, drift = None, None
        NT2 = np.column_stack([o1["normal_force"], o1["tangential_force"]])
    else:
        f2 = excess.make_rhs(p)
        T2, X2, U2 = rk4_zoh(f2, excess.consistent_state(p, 0.0, 0.0, 0.0, 0.0), spec.t_end, PERIOD,
                             SUBSTEPS, **({"signal": inp["signal"]} if "signal" in inp else
                                          {"feedback": lambda t, x: inp["feedback"](t, x[[0, 4, 5, 9]])}))
        f2f = excess.make_rhs(p, with_forces=True)
        u2p = np.concatenate([[U2[0]], U2[:-1]])
        NT2 = np.array([excess.contact_forces(p, x, f2f(t, x, u)[1]) for t, x, u in zip(T2, X2, u2p)])
        drift = np.array([excess.constraint_residual(p, x) for x in X2])
    wall2 = time.perf_counter() - t0

    t0 = time.perf_counter()
    mj = twin.run(spec.t_end, PERIOD, **inp)
    wallm = time.perf_counter() - t0

    om = mj.outputs
    o = p.outline
    mg = p.ball_mass * p.gravity
    N2, Tt2 = NT2[:, 0], NT2[:, 1]
    mu_t = p.traction_limit                      # |T| <= mu R/rho N: two inclined contacts
    model_ok = (N2 > 0.1 * mg) & (np.abs(Tt2) < mu_t * N2)
    n = min(len(T1), len(mj.time))
    t_model_end = _first(~model_ok[:n], T1[:n])
    # MuJoCo: sustained (>= 5 ms) loss of contact or slip; single-sample contact gaps are the
    # crease bounces of the polyline (counted and reported separately)
    t_mj_end = min(_liftoff(om["n_contacts"][:n], T1[:n]),
                   _sustained(np.abs(om["slip"][:n]) >= SLIP_LIMIT, T1[:n]))
    # judged window: a traction margin of 2 (|T| < mu R/rho N / 2) and N > m g / 2; MuJoCo's soft
    # friction creeps in proportion to |T| / (mu f_n) and the crease bounces grow as N falls.
    margin_ok = (N2 > 0.5 * mg) & (np.abs(Tt2) < 0.5 * mu_t * N2)
    t_margin = _first(~margin_ok[:n], T1[:n])
    # ... and the twin can represent the motion: no vertex hops (N > m v^2/rho', model 1's
    # speed and force). Past hop onset the capsule chain, not the outline, sets the ball's path
    # and force; the window ends there for EVERY record.
    v1 = o.centre_path_speed(X1[:n, 1]) * X1[:n, 3]
    hop = p.ball_mass * v1**2 / p.vertex_arc_radius >= o1["normal_force"][:n]
    t_hop = _first(hop, T1[:n])
    t_rolling = min(t_margin, t_mj_end, spec.t_aim)
    t_window = min(t_rolling, t_hop)
    ends = {"traction/force margin (model)": t_margin, "MuJoCo contact loss or slip": t_mj_end,
            "vertex-hop onset (twin resolution)": t_hop, "aim window": spec.t_aim}
    # sliding phase from the last period boundary before the traction limit: the sharp lift-off
    slip = np.flatnonzero(np.abs(Tt2[:n]) >= mu_t * N2[:n])
    slide = None
    if slip.size and slip[0] >= 1:
        k = slip[0]
        slide = sliding.lift_off(p, T1[k - 1], X1[k - 1], float(np.sign(Tt2[k])), spec.t_end, PERIOD, SUBSTEPS,
                                 **inp)
    cut = lambda d: {k: v[:n] for k, v in d.items()}  # noqa: E731
    return dict(
        spec=spec, params=p, outline=o, mg=mg, mj=mj, quick=quick,
        T=T1[:n], X1=X1[:n], U=U1[:n], o1=cut(o1), om=cut(om),
        wrong_xz=None if wrong is None else wrong[:n],
        X2=None if X2 is None else X2[:n], N2=N2[:n], T2=Tt2[:n],
        drift=None if drift is None else drift[:n],
        t_model_end=t_model_end, t_mj_end=t_mj_end, t_window=t_window, t_margin=t_margin,
        t_hop=t_hop, t_rolling=t_rolling, window_limit=min(ends, key=ends.get),
        t_N0=_first(N2[:n] <= 0.0, T1[:n]),
        t_slip_model=_first(np.abs(Tt2[:n]) >= mu_t * N2[:n], T1[:n]),
        t_liftoff_mj=_liftoff(om["n_contacts"][:n], T1[:n]),
        slide=slide, t_slide_N0=slide["t_liftoff"] if slide else float("inf"),
        wall=dict(load=t_load, model1=wall1, model2=wall2, mujoco=wallm),
    )


def _sustained(mask, t, hold=5):
    """First time from which ``mask`` holds for ``hold`` consecutive samples (inf if never)."""
    run = 0
    for i, m in enumerate(mask):
        run = run + 1 if m else 0
        if run == hold:
            return float(t[i - hold + 1])
    return float("inf")


def _liftoff(n_contacts, t, hold=5):
    """First time after which MuJoCo has no ball contact for ``hold`` consecutive samples (5 ms)."""
    return _sustained(n_contacts == 0, t, hold)


def _metrics(r: dict) -> list[CaseRecord]:
    spec, p, o = r["spec"], r["params"], r["outline"]
    T, X1, o1, om = r["T"], r["X1"], r["o1"], r["om"]
    w = T <= r["t_window"] + 1e-12
    wall = sum(r["wall"].values())
    recs = []
    S = spec.name

    def rec(ref, cand, metric, value, tol, bound="max", note=""):
        recs.append(judge(NAME, S, ref, cand, metric, value, tol, wall, bound=bound, note=note))

    win_note = f"window 0-{r['t_window']:.3f} s (rolling holds on both sides)"
    e_pos = np.linalg.norm(om["ball_xz"] - o1["ball_xz"], axis=1)
    rec("model1", "mujoco", "ball_position_max_abs_m", e_pos[w].max(),
        TOL_POSITION_M if S == "pulse" else TOL_POSITION_LATE_M, note=win_note)
    rec("model1", "mujoco", "frame_angle_max_abs_rad", np.abs(om["theta"] - X1[:, 0])[w].max(), TOL_THETA_RAD,
        note=win_note)
    s1 = o.centre_path_arc_length(X1[:, 1])
    sm = o.centre_path_arc_length(om["beta"])
    rec("model1", "mujoco", "outline_position_max_abs_m", np.abs(sm - s1)[w].max(), None,
        note="arc length of the ball-centre path; " + win_note)
    dspin = (om["spin"] - o1["spin"])[w]
    rec("model1", "mujoco", "ball_spin_rms_rad_s", float(np.sqrt(np.mean(dspin**2))), TOL_SPIN_RMS_RAD_S,
        note=win_note)
    rec("model1", "mujoco", "ball_spin_max_abs_rad_s", np.abs(dspin).max(), None,
        note="max: single samples at crease bounces; " + win_note)
    Nm = _lowpass(om["mean_normal_force"])
    N1 = _lowpass(o1["mean_normal_force"])
    far = w & (o1["normal_force"] > 0.5 * r["mg"]) & np.isfinite(Nm)
    far[0] = False
    rel = np.abs(Nm - N1) / N1
    filt = f"period means through the same low-pass on both sides ({FORCE_PASSES} x {FORCE_BOX} ms moving average)"
    rec("model1", "mujoco", "normal_force_max_rel_ratio", np.nanmax(rel[far]) if far.any() else np.nan,
        TOL_FORCE_REL, note=f"{filt}, where N > 0.5 m g; " + win_note)
    # past the window's vertex-hop end, up to where rolling would still hold: informational only
    past = (T > r["t_window"] + 1e-12) & (T <= r["t_rolling"] + 1e-12) & (o1["normal_force"] > 0.5 * r["mg"]) \
        & np.isfinite(Nm)
    rec("model1", "mujoco", "normal_force_past_hop_onset_max_rel_ratio",
        np.nanmax(rel[past]) if past.any() else 0.0, None,
        note=f"not judged: the {int(past.sum())} samples after vertex-hop onset (N <= m v^2/rho', "
             f"rho' = {p.vertex_arc_radius * 1e3:.3f} mm) up to {r['t_rolling']:.3f} s, where the twin's ball "
             "hops over the capsule-chain vertices")
    rec("model1", "mujoco", "hop_regime_samples_count", int(past.sum()), None,
        note="samples cut from the window by the vertex-hop end" +
             (f" (hop onset {r['t_hop']:.3f} s)" if np.isfinite(r["t_hop"]) else ""))
    box = lambda x: _moving_average(x, 11)  # noqa: E731
    Nb, N1b = box(om["mean_normal_force"]), box(o1["mean_normal_force"])
    ok = w & (o1["normal_force"] > 0.5 * r["mg"]) & np.isfinite(Nb)
    ok[0] = False
    rec("model1", "mujoco", "normal_force_box10ms_max_rel_ratio",
        (np.abs(Nb - N1b)[ok] / N1b[ok]).max() if ok.any() else np.nan, None,
        note="the former protocol (one 11-sample box, whole window): passes MuJoCo's velocity jitter")
    mean = np.abs(om["mean_normal_force"] - o1["mean_normal_force"])[far] / o1["normal_force"][far]
    rec("model1", "mujoco", "normal_force_period_mean_max_rel_ratio", mean.max() if mean.size else np.nan, None,
        note="1 ms impulse means, unfiltered: crease impacts of the polyline")
    raw = np.abs(om["normal_force"] - o1["normal_force"])[far] / o1["normal_force"][far]
    rec("model1", "mujoco", "normal_force_raw_max_rel_ratio", raw.max() if raw.size else np.nan, None,
        note="instantaneous (last step of the period)")
    gaps = int(np.sum(om["n_contacts"][w] == 0))
    rec("model1", "mujoco", "contact_gap_samples_count", gaps, None,
        note="samples without any ball contact inside the window (crease bounces)")
    # model 1 vs model 2 (before contact loss only)
    wm = T <= min(r["t_model_end"], spec.t_end)
    X2 = r["X2"]
    if X2 is not None:
        rec("model1", "model2", "ball_position_max_abs_m",
            np.linalg.norm(X2[:, 1:3] - o1["ball_xz"], axis=1)[wm].max(), TOL_MODELS_M)
        rec("model1", "model2", "normal_force_max_abs_N", np.abs(r["N2"] - o1["normal_force"])[wm].max(),
            TOL_MODELS_N)
        rec("model2", "model2", "constraint_drift_max_abs_m", np.abs(r["drift"][wm, :2]).max(), TOL_MODELS_M,
            note="Baumgarte alpha = 200 1/s")
    rec("model1", "mujoco", "slip_velocity_max_abs_m_s", np.abs(om["slip"])[w].max(), None,
        note="MuJoCo soft-friction creep at the contact, along the outline")
    rec("model1", "mujoco", "creep_distance_m", float(np.sum(np.abs(om["slip"][w])) * PERIOD), None,
        note="integral of |slip| over the window (sampled each period)")
    rec("model1", "mujoco", "offset_error_max_abs_m", np.abs(om["offset"] - p.rho)[w].max(), None,
        note="ball-centre distance from the outline minus rho: penetration + chord ripple")
    # rolling rule on MuJoCo's own kinematics
    rule_c = om["theta_dot"] + o.centre_path_speed(om["beta"]) * om["beta_dot"] / p.rho
    rule_o = om["theta_dot"] + o.outline_speed(om["beta"]) * om["beta_dot"] / p.rho
    rms = lambda x: float(np.sqrt(np.mean(x[w] ** 2)))  # noqa: E731
    rec("rule:centre-path", "mujoco", "spin_rule_rms_rad_s", rms(om["spin"] - rule_c), TOL_RULE_RAD_S,
        note="omega = theta' + s_p' beta'/rho on MuJoCo's trajectory; by construction this residual is "
             "-slip/rho (it restates the slip record, it is no independent test)")
    rec("rule:outline", "mujoco", "spin_rule_rms_rad_s", rms(om["spin"] - rule_o), MIN_WRONG_RULE_RAD_S,
        bound="min", note="the other public variant (outline arc length): must be clearly off (it differs "
                          "from the centre-path residual by gamma' beta'); the dynamic test is model1:outline-rule")
    if r.get("wrong_xz") is not None:
        e_wrong = np.linalg.norm(om["ball_xz"] - r["wrong_xz"], axis=1)[w].max()
        rec("model1:outline-rule", "mujoco", "ball_position_max_abs_m", e_wrong, 10 * TOL_POSITION_M,
            bound="min", note="model 1 with the outline-arc-length rolling term: must miss MuJoCo by far "
                              "more than the aim (dynamic confirmation of the centre-path term)")
    need = spec.t_aim if r["t_model_end"] > spec.t_aim else WINDOW_MIN_FRACTION * r["t_model_end"]
    rec("model1", "mujoco", "window_end_s", r["t_window"], need, bound="min",
        note=f"ended by: {r['window_limit']}; model valid until {r['t_model_end']:.3f} s, MuJoCo rolling "
             f"until {r['t_mj_end']:.3f} s, vertex hops from {r['t_hop']:.3f} s; required: "
             + ("the aim window" if r["t_model_end"] > spec.t_aim else
                f"{WINDOW_MIN_FRACTION:g} x the model's validity end"))
    # how often the twin's ball touches the plates once the vertex hops start (until MuJoCo's lift-off)
    hop_on = (T >= r["t_hop"]) & (T < min(r["t_liftoff_mj"], T[-1] + 1.0))
    rec("model1", "mujoco", "contact_fraction_after_hop_onset_ratio",
        float(np.mean(om["n_contacts"][hop_on] > 0)) if hop_on.any() else 1.0, None,
        note=f"fraction of the {int(hop_on.sum())} samples from vertex-hop onset to MuJoCo lift-off with any "
             "ball contact: past hop onset the twin's ball flies between vertices, so its lift-off time is set "
             "by the capsule chain as much as by the dynamics and is resolved only to the bracket below")
    if S == "contact_loss":
        # quick mode: model 1's N and T (equal to model 2's multipliers to 4e-8 N), labelled model1
        ref = "model1" if r.get("quick") else "model2"
        lo, hi = r["t_slip_model"] - LIFTOFF_MARGIN_S, r["t_slide_N0"] + LIFTOFF_MARGIN_S
        rec(ref, "mujoco", "liftoff_after_slip_onset_s", r["t_liftoff_mj"] - lo, 0.0, bound="min",
            note=f"MuJoCo lift-off {r['t_liftoff_mj']:.3f} s, {ref} slip onset (|T| = mu R/rho N) "
                 f"{r['t_slip_model']:.3f} s")
        ok_sign = r["slide"] is not None and r["slide"]["slip_sign_ok"]
        rec(ref, "mujoco", "liftoff_before_sliding_normal_zero_s", hi - r["t_liftoff_mj"] if ok_sign else np.nan,
            0.0, bound="min", note=f"sliding phase ({ref}'s state at the slip onset, kinetic friction mu R/rho N): "
                                   f"N = 0 at {r['t_slide_N0']:.3f} s (rolling model: {r['t_N0']:.3f} s)")
        rec(ref, "mujoco", "liftoff_time_difference_s", abs(r["t_liftoff_mj"] - r["t_slide_N0"]), None,
            note="MuJoCo lift-off against the sliding phase's N = 0; the twin's ball already flies between "
                 "vertices part of the time (contact_fraction_after_hop_onset_ratio)")
    return recs


def _simulate_task(task):
    name, path, quick = task
    return simulate(name, path, quick)


def simulate_all(names, model_path=None, jobs: int = 1, progress=None, quick: bool = False) -> dict:
    """``{name: simulate(name)}``, scenarios spread over ``jobs`` forked processes."""
    path = str(model_path) if model_path is not None else None
    reduced.compiled("centre")                      # derive before forking
    if not quick:
        reduced.compiled("outline"), excess.compiled()
    done = (lambda t: progress(f"butterfly: {t[0]}")) if progress else None
    res = run_tasks(_simulate_task, [(s, path, quick) for s in names], jobs=jobs, on_done=done)
    return dict(zip(names, res))


def validate_model(model, label) -> None:
    """Raise ModelError (or OutsideAnalyticModel) if ``model`` cannot be cross-validated: the
    :class:`Params` checks (names, parameters, closed mirrored capsule chains on the stated outline,
    ball collision masks, unrotated frame) and the chord-ripple measurement (raises if the chain's
    ball-centre locus leaves the 1e-4 m measuring bracket)."""
    params = Params.from_model(model, label)
    centre_locus_ripple(model, params, n_samples=2000)


def run(model_path=None, scenario=None, *, jobs: int = 1, progress=None, quick: bool = False) -> list[CaseRecord]:
    """Judged records of one scenario (or all) on the given MJCF (default: the bundled one).

    ``quick``: model 1 against MuJoCo only (no model 2, no outline-rule integration): the
    check of one MJCF for the variants/sweep workflow, about 40 % less analytic work.
    The geometry records (measured chord ripple of the capsule chain) come first in every run.
    Parameters the analytic model cannot represent raise
    :class:`~crossval.errors.OutsideAnalyticModel` (from :class:`Params`).
    """
    names = SCENARIOS if scenario is None else (scenario,)
    for s in names:
        if s not in SPECS:
            raise ValueError(f"unknown butterfly scenario {s!r}; known: {SCENARIOS}")
    out = geometry_records(model_path)               # the twin's outline resolution, judged every run
    results = simulate_all(names, model_path, jobs, progress, quick)
    for s in names:
        out += _metrics(results[s])
    return out


# ------------------------------------------------------------------------------- report
def geometry_records(model_path=None) -> list[CaseRecord]:
    """Measured chord ripple of the capsule chain (ball-centre locus against the exact path)."""
    t0 = time.perf_counter()
    twin = Twin(Path(model_path) if model_path is not None else DEFAULT_MODEL)
    beta, ripple = centre_locus_ripple(twin.model, twin.params, n_samples=8000)
    concave = twin.params.outline.dnormal_angle(beta) < 0
    wall = time.perf_counter() - t0
    note = (f"{twin.params.n_pieces} capsules per plate; the in-plane lever arm to the contact is rho "
            "exactly for every piece, so the rolling radius is not changed by the piece radius")
    return [judge(NAME, "geometry", "exact_centre_path", "capsule_chain", "centre_locus_ripple_max_abs_m",
                  np.abs(ripple).max(), 2e-6, wall,
                  note="tolerance: a tenth of the 2e-5 m position aim; " + note),
            judge(NAME, "geometry", "exact_centre_path", "capsule_chain", "centre_locus_ripple_concave_max_abs_m",
                  np.abs(ripple[concave]).max(), None, wall, note="concave dips (creases at the vertices)")]



def errata(params) -> list[Erratum]:
    """The thesis's printed constraints against the exact geometry (numbers measured here)."""
    o = params.outline
    beta = np.linspace(-np.pi, np.pi, 20001)
    radial_rho = o.radial_offset_path(beta, params.rho)
    radial_R = o.radial_offset_path(beta, params.ball_radius)
    # distance of the radial-offset points from the exact centre path (via the footpoint)
    _, d_rho = o.footpoint(radial_rho)
    _, d_R = o.footpoint(radial_R)
    err_rho = np.abs(d_rho - params.rho).max()
    err_R = np.abs(d_R - params.rho).max()
    # tangent angle: thesis tan(xi_p) = delta'(theta_p); exact angle from the radial direction
    mu_exact = np.arctan(o.ddelta(beta) / o.delta(beta))
    mu_thesis = np.arctan(o.ddelta(beta))          # derivative at beta, not divided by delta
    theta_p = np.linspace(-np.pi, np.pi, 2001)
    mu_literal = np.abs(np.arctan(o.ddelta(theta_p))[:, None] - mu_exact[None, ::10]).max()
    arc_gap = o.centre_path_perimeter - o.outline_perimeter
    # 5.20: beta from the horizontal (thesis text) fed into delta(.) of eq. 4.2 (from the vertical)
    swap = np.abs(o.delta(np.pi / 2 - beta) - o.delta(beta)).max()
    # 5.22 at seeded random states, read as favourably as possible (r = rho, delta at the footpoint)
    e522 = _eq_5_22_errors(params)
    src = "Murad 2018, NTNU MSc thesis"
    return [
        Erratum(NAME, src, "eq. 5.13 inertia matrix", "diag(J_p, m_b, m_b, J_b)", "diag(J_f, m, m, J_b) (+0 for beta)",
                "agrees", "same kinetic energy 5.5; used as model 2's M"),
        Erratum(NAME, src, "eq. 5.14 gravity vector", "[0 0 m_b g 0]", "m g on the vertical ball coordinate", "agrees",
                "q ordered [theta_p, x_b, y_b, theta_b]"),
        Erratum(NAME, src, "eq. 5.20 beta", "atan2(y_b/x_b), 'the angle between the ball and the horizontal plane'",
                "atan2(x_b, z_b): eq. 4.2 measures beta from the frame's vertical axis", "erratum",
                "the one-argument atan2 is notation, but the angle is not: the text and atan2(y/x) measure it from "
                "the horizontal while delta(.) of eq. 4.2 (used in 5.17) takes it from the vertical, so 5.17 reads "
                f"delta(pi/2 - alpha) = a + b cos 2 alpha instead of delta(alpha): up to 2b = {swap*1e3:.1f} mm off"),
        Erratum(NAME, src, "eqs. 5.16-5.19 offset constraint", "R_c - (delta(alpha) + r), alpha = polar angle of ball",
                "[x_b, z_b] = R(theta) (c(beta) + rho n(beta)), beta = footpoint, rho = sqrt(R^2 - d^2)", "erratum",
                f"radial offset instead of normal offset: {err_rho*1e3:.3f} mm off the exact centre path even with "
                f"r = rho; with r = ball radius R {err_R*1e3:.3f} mm (max over the outline)"),
        Erratum(NAME, src, "eq. 5.21 first non-slip constraint", "s - theta_b r = const (s outline arc length)",
                "rho (phi_b - theta_p) - s_p(beta) = const (s_p ball-centre path arc length)", "erratum",
                f"wrong arc length (s_p - s_c = rho (gamma - gamma_0); a full lap differs by 2 pi rho = "
                f"{arc_gap*1e3:.2f} mm), the frame rotation is missing, r instead of rho; the correct constraint "
                "IS integrable (holonomic). Dynamic evidence: model 1 with the outline arc length misses MuJoCo "
                "by mm (record model1:outline-rule)"),
        Erratum(NAME, src, "eq. 5.22 its rate form",
                "sqrt(x_b'^2 + y_b'^2) - delta(beta) theta_p' - theta_b' r = 0",
                "rho (omega_b - theta_p') = s_p'(beta) beta' (signed, relative to the frame)", "erratum",
                "not the derivative of 5.21: the frame-relative rate s' is replaced by the unsigned world "
                "speed of the ball centre minus the magnitude delta theta_p' (right only if the two velocities "
                "are parallel and the ball moves forward), and r stands for rho. Read as favourably as "
                f"possible (r = rho, delta at the footpoint), at {e522['n']} seeded random states it gives the "
                f"wrong spin sign in {e522['sign']*100:.0f} % and a median relative spin error of "
                f"{e522['median']*100:.0f} %; its non-integrability is a consequence of the unsigned speed"),
        Erratum(NAME, src, "eqs. 5.26-5.27 contact tangent angle", "tan(xi_p) = delta'(theta_p); xi = xi_p + beta + theta_p",
                "tan(mu) = delta'(beta) / delta(beta), normal angle gamma = beta - mu (frame)", "erratum",
                f"two errors in 5.26: read literally (derivative at the frame angle theta_p) the angle is off by "
                f"{np.abs(mu_exact).max():.3f} rad with the frame level and up to {mu_literal:.3f} rad over frame "
                f"angles; even at beta, not dividing by delta leaves {np.abs(mu_thesis - mu_exact).max():.3f} rad. "
                "5.27 adds theta_p to beta, which by 5.19-5.20 is already the inertial angle (alpha + theta_p): "
                "theta_p is counted twice, an error of theta_p itself (up to pi over a turn)"),
        Erratum(NAME, src, "eqs. 5.24-5.25 second non-slip constraint",
                "x_b' = theta_b' r sin(xi) - delta(beta) theta_p' sin(theta_p)",
                "v_b = R(theta) [s_p' beta' t + theta' J p], J p = [p_z, -p_x]", "erratum",
                "frame-velocity term uses the outline point and the frame angle instead of the ball centre p: "
                f"with the frame level and the ball in the upper dip it points along e_z (magnitude "
                f"delta theta' = {o.delta(0.0):.4f} theta') where the exact term is theta' |p| e_x = "
                f"{o.delta(0.0) + params.rho:.4f} theta' e_x (90 deg off, {o.delta(0.0) / (o.delta(0.0) + params.rho):.3f} "
                "in magnitude); spin term uses the ball radius instead of rho"),
    ]


def _eq_5_22_errors(params, n: int = 2000, seed: int = 20240604) -> dict:
    """Spin predicted by thesis eq. 5.22 (r = rho, delta at the footpoint) against the exact rule at
    seeded random states (theta, beta uniform; theta' ~ N(0, 2), beta' ~ N(0, 3))."""
    o = params.outline
    rng = np.random.default_rng(seed)
    th, be = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    thd, bed = rng.normal(0, 2, n), rng.normal(0, 3, n)
    c, s = np.cos(th), np.sin(th)
    pf, tf = o.centre_path(be), o.unit_tangent(be)
    rot = lambda v: np.column_stack([c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1]])  # noqa: E731
    P, tw = rot(pf), rot(tf)
    v = (o.centre_path_speed(be) * bed)[:, None] * tw + thd[:, None] * np.column_stack([P[:, 1], -P[:, 0]])
    exact = thd + o.centre_path_speed(be) * bed / params.rho
    thesis = (np.linalg.norm(v, axis=1) - o.delta(be) * thd) / params.rho
    return dict(n=n, sign=float(np.mean(np.sign(thesis) != np.sign(exact))),
                median=float(np.median(np.abs(thesis - exact) / np.abs(exact))))


def _figures(results: dict, out_dir: Path) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    r = results["pulse"]
    o = r["outline"]
    beta = np.linspace(-np.pi, np.pi, 2000)
    fig, ax = plt.subplots(1, 2, figsize=(11, 5))
    c, pth = o.contact_point(beta), o.centre_path(beta)
    for a in ax:
        a.plot(c[:, 0], c[:, 1], "k-", lw=1, label="outline delta(beta)")
        a.plot(pth[:, 0], pth[:, 1], "b-", lw=0.8, label="exact ball-centre path")
    for name, col in (("contact_loss", "m"), ("pd_turn", "g"), ("pulse", "r")):
        rr = results[name]
        w = rr["T"] <= rr["t_window"]
        th = rr["om"]["theta"]
        xz = rr["om"]["ball_xz"]
        pf = np.column_stack([np.cos(th) * xz[:, 0] - np.sin(th) * xz[:, 1],
                              np.sin(th) * xz[:, 0] + np.cos(th) * xz[:, 1]])   # R(theta)^T P
        p1 = o.centre_path(rr["X1"][:, 1])
        for a in ax:
            a.plot(pf[w, 0], pf[w, 1], col + ".", ms=2, label=f"MuJoCo {name}")
            a.plot(p1[w, 0], p1[w, 1], col + "-", lw=0.6, label=f"model 1 {name}")
    ax[0].set_aspect("equal")
    ax[0].legend(fontsize=6)
    ax[0].set_title("frame coordinates (m)")
    ax[1].set_xlim(-0.06, 0.06)
    ax[1].set_ylim(0.07, 0.095)
    ax[1].set_title("zoom on the upper dip")
    fname = "butterfly_outline.png"
    fig.savefig(out_dir / fname, dpi=110)
    plt.close(fig)
    files.append(fname)

    for name in SCENARIOS:
        rr = results[name]
        T, X1, o1, om = rr["T"], rr["X1"], rr["o1"], rr["om"]
        w = T <= rr["t_window"]
        fig, ax = plt.subplots(4, 2, figsize=(11, 10), sharex=True)
        Nm = _lowpass(om["mean_normal_force"])
        N1 = _lowpass(o1["mean_normal_force"])
        pairs = [("frame angle (rad)", X1[:, 0], om["theta"]),
                 ("ball-centre arc length s_p (m)", o.centre_path_arc_length(X1[:, 1]),
                  o.centre_path_arc_length(om["beta"])),
                 ("ball spin (rad/s)", o1["spin"], om["spin"]),
                 ("normal force, low-passed (N)", N1, Nm)]
        for i, (lab, a1, am) in enumerate(pairs):
            if i == 3:
                ax[i, 0].plot(T, om["normal_force"], color="0.8", lw=0.5, label="MuJoCo instantaneous")
            alive = T <= rr["t_N0"]           # the rolling models end where N reaches zero
            ax[i, 0].plot(T[alive], a1[alive], "b-", label="model 1")
            ax[i, 0].plot(T, am, "r--", label="MuJoCo")
            if i == 3:
                ax[i, 0].plot(T[alive], rr["N2"][alive], "g:", label="model 2 (multiplier)")
                if rr["slide"] is not None:
                    sl = rr["slide"]
                    ax[i, 0].plot(sl["time"], sl["normal_force"], "c-", lw=1, label="sliding phase")
                ax[i, 0].axhline(0, color="k", lw=0.5)
                t_hop = rr["t_hop"]
                if np.isfinite(t_hop):
                    ax[i, 0].axvline(t_hop, color="m", ls="--", lw=0.8, label="vertex hops from")
            ax[i, 0].set_ylabel(lab, fontsize=8)
            ax[i, 0].axvline(rr["t_window"], color="k", ls=":", lw=0.8)
            d = np.abs(am - a1)
            ok = w & np.isfinite(d)
            ax[i, 1].semilogy(T[ok], np.maximum(d[ok], 1e-16), "k-", lw=0.7, label=lab.split(" (")[0])
            ax[i, 1].set_ylabel("|MuJoCo - model 1|", fontsize=8)
            ax[i, 1].legend(fontsize=7)
        e = np.linalg.norm(om["ball_xz"] - o1["ball_xz"], axis=1)
        ax[1, 1].semilogy(T[w], np.maximum(e[w], 1e-16), "m-", lw=0.7, label="ball position (m)")
        ax[1, 1].legend(fontsize=7)
        ax[0, 0].legend(fontsize=7)
        ax[3, 0].legend(fontsize=7)
        ax[3, 0].set_xlabel("t (s)")
        ax[3, 1].set_xlabel("t (s) (comparison window)")
        fig.suptitle(f"butterfly {name}")
        fname = f"butterfly_{name}.png"
        fig.tight_layout()
        fig.savefig(out_dir / fname, dpi=100)
        plt.close(fig)
        files.append(fname)
    return files


def report(out_dir: Path, model_path=None, *, jobs: int | None = None, progress=None) -> ReportSection:
    """Run all scenarios, write the PNG figures into ``out_dir``, return the report section."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = default_jobs() if jobs is None else jobs
    results = simulate_all(SCENARIOS, model_path, jobs, progress)
    cases = geometry_records(model_path)
    for s in SCENARIOS:
        cases += _metrics(results[s])
    p = results["pulse"]["params"]
    files = _figures(results, out_dir)
    err = errata(p)
    lines = [f"## Butterfly robot ({p.source})", "",
             f"Ball R = {p.ball_radius} m, d = {p.half_distance} m, rolling radius rho = {p.rho:.6f} m; "
             f"{p.n_pieces} capsules per plate (edge-vertex error {p.edge_error:.1e} m).", "",
             "**Rolling term.** The no-slip condition gives rho (omega_b - theta') = d s_p/dt with s_p the arc "
             "length of the *ball-centre path*; the variant with the outline arc length omits the turning of "
             "the normal (coin-rotation paradox). MuJoCo confirms it dynamically: model 1 with the outline term "
             "misses MuJoCo's ball by millimetres (record model1:outline-rule); kinematically, MuJoCo's spin "
             "follows the centre-path rule (spin_rule_rms; that residual is -slip/rho by construction).", "",
             "**Comparison window** (every judged record): rolling with margin on both sides "
             "(N > m g/2, |T| < mu (R/rho) N/2) and no vertex hops (N > m v^2/rho'): the 1 % force aim is "
             "judged up to the onset of the vertex-hop regime; beyond it the force is reported, unjudged.", "",
             "| scenario | reference | candidate | metric | value | tolerance | pass |",
             "|---|---|---|---|---|---|---|"]
    for c in cases:
        tol = "-" if c.tolerance is None else (("<= " if c.bound == "max" else ">= ") + f"{c.tolerance:.3g}")
        lines.append(f"| {c.scenario} | {c.reference} | {c.candidate} | {c.metric} | {c.value:.4g} | {tol} | "
                     f"{'-' if c.tolerance is None else ('yes' if c.passed else 'NO')} |")
    lines += ["", "Contact loss: " + ", ".join(
        f"{s}: model 2 slip onset (|T| = mu R/rho N) {results[s]['t_slip_model']:.3f} s, N = 0 rolling "
        f"{results[s]['t_N0']:.3f} s / sliding {results[s]['t_slide_N0']:.3f} s, "
        f"MuJoCo lift-off {results[s]['t_liftoff_mj']:.3f} s" for s in SCENARIOS), ""]
    lines += ["| item | printed | derived | verdict | evidence |", "|---|---|---|---|---|"]
    lines += [f"| {e.item} | {e.printed} | {e.derived} | {e.verdict} | {e.evidence} |" for e in err]
    lines += [""] + [f"![{f}]({f})" for f in files]
    return ReportSection(system=NAME, title="Butterfly robot", markdown="\n".join(lines), figures=files,
                         cases=cases, errata=err, wall_s=time.perf_counter() - t0)
