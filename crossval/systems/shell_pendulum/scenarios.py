"""Scenarios and tolerances of the pendulum-driven ball robot (Ylikorpi et al., Figs. 2 and 3).

``open_loop``
    raised-cosine torque pulse ``tau(t) = 0.5 (1 - cos(2 pi t / 5 s))`` N m for
    0 <= t <= 5 s, zero after; 10 s simulated.  Held over 1 ms periods,
    sampled at each period's midpoint.
``closed_loop``
    sampled PI control of the ball's angular velocity to -5 rad/s, P = 0.1,
    I = 0.3, evaluated every 5 ms on the state measured at the sample instant;
    30 s.  The law is ``tau = -(P e + I integral e)`` with ``e = -5 - omega_b``:
    a positive motor torque tilts the pendulum forward and rolls the ball
    towards negative ball rates (reaction -tau on the shell), so the plant gain
    from tau to omega_b is negative and the sign -1 makes the loop stable
    (with +1 it diverges).
"""
from __future__ import annotations

from functools import partial

from crossval.core.contract import Scenario
from crossval.core.records import Tolerance
from crossval.core.signals import DiscretePI, OpenLoop, RaisedCosinePulse

SYSTEM = "shell_pendulum"
INPUT = "motor_torque"          # N m, the pendulum motor's joint torque

#: The paper's Matlab-vs-Adams figure (Fig. 2 B): ball location difference < 2e-8 m.
PAPER_POSITION_FIGURE = 2e-8
#: Our aim for the six formulations against each other.
FORMULATION_FIGURE = 1e-9
#: The excess-torque variant must differ by at least this much (Fig. 2 A shows
#: the excess curve far from the correct one): 0.1 m is 6.7 orders above the
#: agreement figure, so "differs clearly" cannot be confused with "agrees".
EXCESS_MIN_POSITION = 0.1
#: closed loop: the excess run needs a visibly different motor torque (Fig. 3 B).
EXCESS_MIN_TORQUE = 0.1
#: PI gains of the closed loop (the paper's P = 0.1, I = 0.3)
PI_P, PI_I = 0.1, 0.3


def pulse_law(period: float) -> OpenLoop:
    """The paper's open-loop input: a 1 N m raised-cosine pulse over 5 s, midpoint-sampled."""
    return OpenLoop({INPUT: RaisedCosinePulse(peak=1.0, duration=5.0)}, period)


def pi_law(period: float) -> DiscretePI:
    """The paper's PI loop on the ball rate, target -5 rad/s, sign -1."""
    return DiscretePI(target=-5.0, kp=PI_P, ki=PI_I, period=period, observable="ball_rate",
                      output=INPUT, sign=-1.0)


SCENARIOS = {
    "open_loop": Scenario("open_loop", 10.0, 1e-3, partial(pulse_law, 1e-3),
                          "raised-cosine pulse 0.5 (1 - cos(2 pi t / 5 s)) N m on [0, 5] s; "
                          "10 s; held over 1 ms, sampled at mid-period"),
    "closed_loop": Scenario("closed_loop", 30.0, 5e-3, partial(pi_law, 5e-3),
                            "sampled PI on the ball rate, target -5 rad/s, P = 0.1, I = 0.3, "
                            "sign -1; 30 s; 5 ms sample period"),
}


def tolerances(radius: float) -> dict[str, dict[str, Tolerance]]:
    """Tolerance and reason for each metric, by comparison class.

    The ball angle gets the position figure divided by the shell radius (the
    same figure measured on the shell surface, since x = -R theta_b).  The
    pendulum angle is given the same angular figure: a budget we choose, not
    a consequence (it is stricter than a position figure at the pendulum COM,
    e < R, would be).  The motor torque gets the torque the PI law itself
    makes from errors of that size: P times a rate error of one angle
    tolerance per second plus I times an integrated rate error of one angle
    tolerance, i.e. (P + I x 1 s) times the angle tolerance.
    """
    out = {}
    for cls, pos, why in (
        ("formulation", FORMULATION_FIGURE,
         "our aim, 1e-9 m: the six are one ODE in six coordinate systems, integrated at "
         "rtol 1e-12"),
        ("mujoco", PAPER_POSITION_FIGURE, "the paper's Matlab-vs-Adams figure (Fig. 2 B)"),
        ("integrator", PAPER_POSITION_FIGURE,
         "the paper's figure: ode45 settings must be as good as Matlab was"),
    ):
        ang = pos / radius
        out[cls] = {
            "ball_position_max_abs_m": Tolerance(pos, why),
            "ball_position_rms_m": Tolerance(pos, why),
            "ball_angle_max_abs_rad": Tolerance(ang, "position figure / R"),
            "pendulum_angle_max_abs_rad": Tolerance(ang, "the ball's angular figure (a chosen budget)"),
            "motor_torque_max_abs_Nm": Tolerance((PI_P + PI_I) * ang,
                                                 "(P + I x 1 s) x angle tolerance: the PI law's "
                                                 "torque for errors of that size"),
        }
    return out
