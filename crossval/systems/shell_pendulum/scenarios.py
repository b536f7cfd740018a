"""Scenarios, tolerances and the comparison of shell-pendulum runs.

Scenarios (Ylikorpi et al., Figs. 2 and 3):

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

from dataclasses import dataclass

import numpy as np

from crossval.records import CaseRecord, judge
from crossval.signals import DiscretePI, InputLaw, OpenLoop, RaisedCosinePulse
from crossval.trajectory import Trajectory

SYSTEM = "shell_pendulum"

#: The paper's Matlab-vs-Adams figure (Fig. 2 B): ball location difference < 2e-8 m.
PAPER_POSITION_FIGURE = 2e-8
#: The issue's bound for the six formulations against each other.
FORMULATION_FIGURE = 1e-9
#: The excess-torque variant must differ by at least this much (Fig. 2 A shows
#: the excess curve far from the correct one): 0.1 m is 6.7 orders above the
#: agreement figure, so "differs clearly" cannot be confused with "agrees".
EXCESS_MIN_POSITION = 0.1
#: closed loop: the excess run needs a visibly different motor torque (Fig. 3 B).
EXCESS_MIN_TORQUE = 0.1


@dataclass(frozen=True)
class Scenario:
    name: str
    t_final: float
    hold_period: float
    description: str

    def law(self) -> InputLaw:
        if self.name == "open_loop":
            return OpenLoop(RaisedCosinePulse(peak=1.0, duration=5.0), self.hold_period)
        return DiscretePI(target=-5.0, kp=0.1, ki=0.3, period=self.hold_period,
                          observable="ball_rate", sign=-1.0)


SCENARIOS = {
    "open_loop": Scenario("open_loop", 10.0, 1e-3,
                          "raised-cosine pulse 0.5 (1 - cos(2 pi t / 5 s)) N m on [0, 5] s; "
                          "10 s; held over 1 ms, sampled at mid-period"),
    "closed_loop": Scenario("closed_loop", 30.0, 5e-3,
                            "sampled PI on the ball rate, target -5 rad/s, P = 0.1, I = 0.3, "
                            "sign -1; 30 s; 5 ms sample period"),
}


def tolerances(radius: float) -> dict[str, dict[str, tuple[float, str]]]:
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
    P, I = 0.1, 0.3
    out = {}
    for cls, pos, why in (
        ("formulation", FORMULATION_FIGURE,
         "the issue's 1e-9 m: the six are one ODE in six coordinate systems, integrated at "
         "rtol 1e-12"),
        ("mujoco", PAPER_POSITION_FIGURE, "the paper's Matlab-vs-Adams figure (Fig. 2 B)"),
        ("integrator", PAPER_POSITION_FIGURE,
         "the paper's figure: ode45 settings must be as good as Matlab was"),
    ):
        ang = pos / radius
        out[cls] = {
            "ball_position_max_abs_m": (pos, why),
            "ball_position_rms_m": (pos, why),
            "ball_angle_max_abs_rad": (ang, "position figure / R"),
            "pendulum_angle_max_abs_rad": (ang, "the ball's angular figure (a chosen budget)"),
            "motor_torque_max_abs_Nm": ((P + I) * ang, "(P + I x 1 s) x angle tolerance: the "
                                        "PI law's torque for errors of that size"),
        }
    return out


def difference_metrics(ref: Trajectory, cand: Trajectory, closed_loop: bool) -> dict[str, float]:
    """Max/RMS differences in the common observables (sampled at the hold instants)."""
    if len(ref.time) != len(cand.time) or np.max(np.abs(ref.time - cand.time)) > 1e-12:
        raise ValueError(f"{ref.label} and {cand.label} are not sampled at the same instants")
    dx = cand["ball_position"] - ref["ball_position"]
    out = {
        "ball_position_max_abs_m": float(np.max(np.abs(dx))),
        "ball_position_rms_m": float(np.sqrt(np.mean(dx**2))),
        "ball_angle_max_abs_rad": float(np.max(np.abs(cand["ball_angle"] - ref["ball_angle"]))),
        "pendulum_angle_max_abs_rad": float(np.max(np.abs(cand["pendulum_angle"]
                                                          - ref["pendulum_angle"]))),
    }
    if closed_loop:
        out["motor_torque_max_abs_Nm"] = float(np.max(np.abs(cand.inputs["motor_torque"]
                                                             - ref.inputs["motor_torque"])))
    return out


def compare(scenario: str, ref: Trajectory, cand: Trajectory, cls: str | None,
            radius: float, *, excess_bound: bool = False) -> list[CaseRecord]:
    """Judged records of ``cand`` against ``ref``.

    ``cls`` selects the tolerance class ("formulation", "mujoco", "integrator"),
    ``excess_bound=True`` instead requires a *minimum* difference (the wrong
    model must be seen to be wrong).
    """
    closed = scenario == "closed_loop"
    metrics = difference_metrics(ref, cand, closed)
    wall = cand.wall_s   # the candidate's own run; the reference's is counted in its own cases
    records = []
    if excess_bound:
        if closed:
            records.append(judge(SYSTEM, scenario, ref.label, cand.label, "motor_torque_max_abs_Nm",
                                 metrics["motor_torque_max_abs_Nm"], EXCESS_MIN_TORQUE, wall,
                                 bound="min", note="the excess variant must differ clearly"))
        else:
            records.append(judge(SYSTEM, scenario, ref.label, cand.label, "ball_position_max_abs_m",
                                 metrics["ball_position_max_abs_m"], EXCESS_MIN_POSITION, wall,
                                 bound="min", note="the excess variant must differ clearly"))
        return records
    tol = tolerances(radius)[cls]
    for metric, value in metrics.items():
        limit, why = tol[metric]
        records.append(judge(SYSTEM, scenario, ref.label, cand.label, metric, value, limit, wall,
                             note=why))
    return records
