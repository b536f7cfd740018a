"""The judged pairs of a shell-pendulum scenario, its devices and its premise.

Comparison classes (tolerances in :func:`.scenarios.tolerances`):

* ``formulation``: the other five formulations against C (and the excess
  variants against C's excess variant);
* ``integrator``: C with the paper's ode45 settings against the tight run;
* ``mujoco``: every MuJoCo twin against the analytic model of the same
  torque application;
* the excess variant against the correct model must differ by at least a
  clear margin (``bound = "min"``).
"""
from __future__ import annotations

from functools import partial

import numpy as np

from crossval.core.contract import Comparison, Runs
from crossval.core.metrics import max_abs, peak_abs, rms
from crossval.core.records import Tolerance

from .scenarios import (EXCESS_MIN_POSITION, EXCESS_MIN_TORQUE, INPUT, PAPER_POSITION_FIGURE,
                        tolerances)
from .sides import REFERENCE

#: metric name -> (measure, observable)
METRICS = {
    "ball_position_max_abs_m": (max_abs, "ball_position"),
    "ball_position_rms_m": (rms, "ball_position"),
    "ball_angle_max_abs_rad": (max_abs, "ball_angle"),
    "pendulum_angle_max_abs_rad": (max_abs, "pendulum_angle"),
    "motor_torque_max_abs_Nm": (max_abs, INPUT),
}


def _measure(metric: str, ref: str, cand: str, runs: Runs) -> float:
    fn, name = METRICS[metric]
    return fn(runs[ref], runs[cand], name)


def _scale(metric: str, ref: str, runs: Runs) -> float:
    """The largest magnitude of the reference's observable: what the metric's tolerance bounds."""
    _, name = METRICS[metric]
    traj = runs[ref]
    return float(np.max(np.abs(traj.inputs[name] if name in traj.inputs and name not in traj
                               else traj[name])))


def _pair(ref: str, cand: str, cls: str, radius: float, closed: bool) -> list[Comparison]:
    tol = tolerances(radius)[cls]
    names = [m for m in METRICS if closed or m != "motor_torque_max_abs_Nm"]
    return [Comparison(ref, cand, m, partial(_measure, m, ref, cand), tol[m],
                       scale=partial(_scale, m, ref)) for m in names]


def _excess_bound(ref: str, cand: str, closed: bool) -> Comparison:
    why = "the excess variant must differ clearly"
    if closed:
        return Comparison(ref, cand, "motor_torque_max_abs_Nm",
                          partial(_measure, "motor_torque_max_abs_Nm", ref, cand),
                          Tolerance(EXCESS_MIN_TORQUE, why, "min"))
    return Comparison(ref, cand, "ball_position_max_abs_m",
                      partial(_measure, "ball_position_max_abs_m", ref, cand),
                      Tolerance(EXCESS_MIN_POSITION, why, "min"))


def comparisons(radius: float, closed: bool, runs: Runs) -> list[Comparison]:
    """All judged pairs of one scenario, in the order of its sides."""
    out: list[Comparison] = []
    ex = "analytic_excess"
    for label, traj in runs.items():
        if label in (REFERENCE, ex):
            continue
        if label.startswith("analytic_") and label.endswith("_excess"):
            out += _pair(ex, label, "formulation", radius, closed)
        elif label == "analytic_C_ode45":
            out += _pair(REFERENCE, label, "integrator", radius, closed)
        elif label.startswith("analytic_"):
            out += _pair(REFERENCE, label, "formulation", radius, closed)
        elif label.endswith("excess"):
            out += _pair(ex, label, "mujoco", radius, closed)
            base = "mujoco_planar" if label == "mujoco_excess" else "mujoco_contact"
            out.append(_excess_bound(base, label, closed))
        else:
            out += _pair(REFERENCE, label, "mujoco", radius, closed)
            out += devices(label, traj, radius)
    out.append(_excess_bound(REFERENCE, ex, closed))
    return out


def devices(label: str, traj, radius: float) -> list[Comparison]:
    """Constraint violation of the modelling device (planar) or slip/penetration (contact).

    The device alone must not use up the agreement budget (the paper's figure):

    * planar: the joint coupling x = -R theta is a position error in itself,
      so its violation must stay below the figure;
    * contact: so must the slip x - (x0 - R theta_b); a penetration p
      shortens the rolling radius by p/2 and over a travel L moves the ball by
      L p / (2 R), so p must stay below 2 R figure / L;
    * the 3D shell's drift out of its plane and the x drift while settling
      get the same position figure.
    """
    budget = PAPER_POSITION_FIGURE
    peak = lambda name: (lambda runs: peak_abs(runs[label], name))  # noqa: E731
    if traj.meta["kind"] == "planar":
        return [Comparison("rolling_constraint", label, "coupling_violation_max_m",
                           peak("coupling_violation"),
                           Tolerance(budget, "joint equality x = -R theta, against the paper's figure"))]
    x = traj["ball_position"]
    travel = float(np.max(np.abs(x - x[0])))
    out = [Comparison("rolling_constraint", label, "slip_max_m", peak("coupling_violation"),
                      Tolerance(budget, "x - (x0 - R theta_b), against the paper's figure")),
           Comparison("rolling_constraint", label, "penetration_max_m", peak("penetration"),
                      Tolerance(2 * radius * budget / max(travel, radius),
                                f"radius shortening p/2 over {travel:.3g} m of travel kept below "
                                "the paper's figure")),
           Comparison("planar_motion", label, "lateral_drift_max_m", peak("lateral"),
                      Tolerance(budget, "the 3D shell must stay in its plane"))]
    settle = traj.meta.get("settle")
    if settle:
        out.append(Comparison("settling", label, "settle_x_drift_m",
                              lambda runs: abs(settle["x_drift_m"]),
                              Tolerance(budget, f"{settle['duration_s']} s at zero input before t = 0"),
                              wall_s=0.0))
    return out


def premise(ref: str) -> Comparison:
    """The scenarios assume the pendulum stays below the horizontal.

    Past it (a variant whose pendulum is too weak for the pulse, or whose PI
    loop with the paper's gains does not stabilise), the pendulum turns over,
    the motion becomes sensitive to rounding, and a point-wise agreement figure
    no longer measures model correctness: two tight integrations of the *same*
    equations then differ by more than the tolerances.  Such a run is outside
    the analytic model's premise, reported with where and when.
    """
    def locate(runs) -> str:
        traj = runs[ref]
        k = int(np.argmax(np.abs(traj["pendulum_angle"]) > np.pi / 2))
        return f"t = {traj.time[k]:.4g} s (pendulum angle {traj['pendulum_angle'][k]:.3g} rad)"

    return Comparison("scenario_premise", ref, "pendulum_angle_peak_rad",
                      lambda runs: peak_abs(runs[ref], "pendulum_angle"),
                      Tolerance(np.pi / 2, "pendulum must stay below horizontal for the agreement "
                                "figures to be meaningful"), premise=True, locate=locate)
