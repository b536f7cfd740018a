"""The butterfly's scenarios (one held-input law feeds every side) and its tolerances.

Hold period 1 ms (10 MuJoCo steps of 1e-4 s); analytic sides: RK4 with 2 steps per period
through :func:`analytic.butterfly.simulate.held_run` (compiled by default).

``pulse``         ball at rest in the upper dip, frame level; zero-impulse sine torque pulse
                  0.008 N m x 0.2 s; 1.6 s, the aim window is the first 1.5 s.
``pd_turn``       PD (poles at -20 1/s) tracks a minimum-jerk full turn of the frame in 4 s.
                  Designed to lose contact: compared while the rolling model is valid.
``contact_loss``  sin^2 torque pulse 0.02 N m x 0.3 s: designed to lose contact; model 2's
                  normal force crosses zero, MuJoCo's lift-off time is compared with the
                  model's slip onset (zero lateral friction) and the sliding phase's N = 0.

Every tolerance is a :class:`~crossval.core.records.Tolerance` carrying its reason
(measurements in notes/butterfly.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

from crossval.core.contract import Scenario
from crossval.core.records import Tolerance
from crossval.core.signals import MinimumJerk, OpenLoop, PDTracking, SinePulse, SineSquaredPulse

PERIOD = 1e-3          # hold period, s (10 MuJoCo steps of 1e-4 s)
SUBSTEPS = 2           # RK4 steps per period (h = 0.5 ms; h-halving changes < 1e-10 m)
CHANNEL = "motor_torque"   # the law's one channel: frame motor torque, N m (actuator "frame_motor")
PD_BANDWIDTH = 20.0    # 1/s, both closed-loop poles of the bare frame


@dataclass(frozen=True)
class ButterflyScenario(Scenario):
    """A scenario with its aim window and whether it is designed to keep contact.

    ``aim`` [s]: the comparison window's longest extent. ``keeps_contact``: the ball is meant to
    roll throughout (``pulse``); False for the scenarios designed to lose contact, whose premise
    records are judged only before the predicted loss (see :mod:`.window`). ``judges_liftoff``:
    MuJoCo's lift-off time is judged against the model's bracket (``contact_loss``).
    """

    aim: float = 0.0
    keeps_contact: bool = True
    judges_liftoff: bool = False


def pulse_law(period: float) -> OpenLoop:
    return OpenLoop({CHANNEL: SinePulse(0.008, 0.2)}, period)


def loss_law(period: float) -> OpenLoop:
    return OpenLoop({CHANNEL: SineSquaredPulse(0.02, 0.3)}, period)


def pd_law(frame_inertia: float, period: float) -> PDTracking:
    return PDTracking.critically_damped(frame_inertia, PD_BANDWIDTH, MinimumJerk(2 * math.pi, 4.0),
                                        period, angle="theta", rate="theta_dot", output=CHANNEL)


def scenarios(params, quick: bool = False) -> dict[str, ButterflyScenario]:
    """The three scenarios (``quick`` changes the sides, not the scenarios)."""
    return {
        "pulse": ButterflyScenario(
            "pulse", 1.6, PERIOD, partial(pulse_law, PERIOD),
            "zero-impulse sine pulse 0.008 N m x 0.2 s, ball at rest in the upper dip", aim=1.5),
        "pd_turn": ButterflyScenario(
            "pd_turn", 1.3, PERIOD, partial(pd_law, params.frame_inertia, PERIOD),
            "PD (poles -20 1/s) tracking a minimum-jerk full turn in 4 s; designed to lose contact",
            aim=1.3, keeps_contact=False),
        "contact_loss": ButterflyScenario(
            "contact_loss", 0.75, PERIOD, partial(loss_law, PERIOD),
            "sin^2 pulse 0.02 N m x 0.3 s; designed to lose contact", aim=0.75, keeps_contact=False,
            judges_liftoff=True),
    }


# ---- force estimator and detection thresholds -----------------------------------------
FORCE_BOX = 5          # samples (5 ms) of the centred moving average, applied FORCE_PASSES times
FORCE_PASSES = 4       # to both sides' 1 ms impulse means (a near-Gaussian low-pass, 17 ms support).
                       # Why not one box (the former 11 samples): it telescopes to
                       # m [v(t + 5.5 ms) - v(t - 5.5 ms)] / 11 ms + m g, two instantaneous samples of
                       # MuJoCo's ball velocity, which carries the polyline's vertex/crease jitter
                       # (piece crossings at 270-640 Hz). This filter passes that band at <= 0.94 %,
                       # with a wider passband (-3 dB at 46 Hz against 40 Hz). notes/butterfly.md.
SLIP_LIMIT = 1e-4      # m/s: MuJoCo "still rolling" threshold (creep while rolling is < 3e-5)
SUSTAINED = 5          # samples (5 ms): a contact loss or slip this long ends rolling
WINDOW_MIN_FRACTION = 0.8
LIFTOFF_MARGIN_S = 0.01

# ---- tolerances ------------------------------------------------------------------------
POSITION_AIM = ("our aim: the ball within 2e-5 m of model 1, about 0.2 % of the 10.8 mm rolling radius, so that "
                "the comparison resolves the rolling term's coin-rotation correction (millimetres) a hundredfold")
FORCE_AIM = ("our aim: the contact normal force within 1 % of the model's multiplier while it is well away from "
             "zero (N > 0.5 m g), so that the model's prediction of contact loss can be trusted")
POSITION = Tolerance(2e-5, POSITION_AIM + "; budget: first-order MuJoCo integrator (dt-halving 1.2e-5 -> "
                           "0.9e-5 m in pulse), crease notches and soft-contact dissipation at the creases "
                           "(0.6 %/s of the oscillation energy), chord ripple 6.2e-7 m (measured)")
POSITION_LATE = Tolerance(5e-5, "windows running towards the friction limit: MuJoCo's soft friction creeps "
                                "in proportion to the traction (creep_distance_m, up to ~1e-5 m) on top of "
                                "the 2e-5 m budget")
THETA = Tolerance(2.5e-4, "semi-implicit Euler's position lags by dt theta'/2 (dt = 1e-4 s, |theta'| <= "
                          "2.2 rad/s -> 1.1e-4 rad), doubled for the ball's reaction torque error")
SPIN_RMS = Tolerance(0.02, "velocity errors ~ (dynamic rate ~10 1/s) x (position budget 2e-5 m) = 2e-4 m/s, "
                           "divided by rho = 0.0108 m; the max is reported, not judged (crease bounces)")
FORCE_REL = Tolerance(0.01, FORCE_AIM + "; judged here on period means through the same "
                            f"low-pass on both sides ({FORCE_PASSES} x {FORCE_BOX} ms moving average)")
MODELS_M = Tolerance(1e-9, "same integrator (RK4, h = 0.5 ms; h-halving changes < 1e-10 m), different ODEs "
                           "(model 2 carries the Baumgarte term): measured <= 1.3e-10 m; 10 x the truncation")
MODELS_N = Tolerance(1e-6, "the multiplier sees the drift through m (alpha^2 e + 2 alpha e'): 1.2e-7 N at the "
                           "position tolerance; measured <= 4.3e-8 N; 1e-6 N = 3e-5 of m g")
DRIFT = Tolerance(1e-9, "Baumgarte alpha = 200 1/s; same budget as the model-1/model-2 positions")
RULE = Tolerance(0.01, "MuJoCo spin against the centre-path rolling rule on MuJoCo's own trajectory; by "
                       "construction this residual is -slip/rho (creep 3e-5 m/s / rho ~ 3e-3 rad/s)")
WRONG_RULE = Tolerance(0.05, "the other public variant (outline arc length) must be clearly off (it differs "
                             "from the centre-path residual by gamma' beta'); the dynamic test is "
                             "model1:outline-rule", bound="min")
WRONG_MODEL = Tolerance(10 * POSITION.limit, "model 1 with the outline-arc-length rolling term must miss MuJoCo "
                                             "by far more than the aim (dynamic confirmation of the centre-path "
                                             "term)", bound="min")
LIFTOFF = Tolerance(0.0, "MuJoCo's lift-off must lie between the slip onset (zero lateral friction) and the "
                         f"sliding phase's N = 0, widened by {LIFTOFF_MARGIN_S * 1e3:g} ms (soft contact decays "
                         "with solref's time constant; the twin's ball already flies between vertices part "
                         "of the time)", bound="min")


def window_tolerance(need: float, reason: str) -> Tolerance:
    """The window must not shrink silently (a lower bound on its end, s)."""
    return Tolerance(need, reason, bound="min")
