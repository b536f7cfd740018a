"""The analytic model's premises, judged on the twin's run, and the device records.

Premises (reference ``scenario_premise``, ``premise=True``: a failure means the
run left the analytic model, verdict ``outside``):

* contact kept: the shell's floor contact persists at every MuJoCo step with a
  positive normal force (no lift-off);
* friction within the cone: the tangential/normal force ratio of the floor
  contact (``mj_contactForce``) stays below the sliding friction mu with a margin;
* rolling without slip: the mean horizontal speed of the shell point at the
  contact (its slip distance over the run's duration) stays below our
  track budget over that duration;
* side slip within bound: the mean side-slip rate |w_ux| of the cart (the
  no-side-slip damper's violation) stays below the rate that would move the
  cart's contact point sideways by that budget over the run.

Means, not peaks: what the slip costs the compared observables is the distance
it accumulates. The free swing's steady contact slip (~4e-6 m/s, first order in
the timestep: the damper's one-step lag) is an integrator artefact of the twin,
removed by the Richardson extrapolation, not a sliding shell; a sliding shell
(friction at the cone) slips at ~1e-2 m/s.

The device records (reference ``constraint``, informational) report the same
violations and the start protocol's residuals.
"""
from __future__ import annotations

import numpy as np

from analytic.sphericle.params import Params
from crossval.core.contract import Comparison, Runs, Scenario
from crossval.core.records import Tolerance

from .scenarios import TRACK_AIM, plain
from .sides import MUJOCO
from .twin import SETTLE

PREMISE = "scenario_premise"
#: the normal force must exceed this fraction of the robot's weight (M_s + M_u) g
CONTACT_FRACTION = 1e-3
#: the tangential force must stay below (1 - this) mu N
CONE_MARGIN = 0.1


def _value(reference: str, candidate: str, metric: str, v: float, tol: Tolerance, premise: bool = False,
           wall: float | None = None) -> Comparison:
    v = float(v)
    return Comparison(reference, candidate, metric, lambda runs, v=v: v, plain(tol), premise, wall)


def _at(traj, index: int, per_step_offset: int = 0) -> float:
    """Time [s] of a per-step diagnostic sample."""
    return (index + per_step_offset) * traj.meta["timestep"]


def premises(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """The four premises of the analytic model on the twin's run (module docstring)."""
    if MUJOCO not in runs:
        return []
    m = runs[MUJOCO]
    t_final = float(m.time[-1])
    normal, tangential = m["normal_force"], m["tangential_force"]
    count = m["contact_count"]
    weight = (params.shell_mass + params.cart_mass) * params.gravity
    f_min = CONTACT_FRACTION * weight
    i_min = int(np.argmin(normal))
    lost = np.flatnonzero((count != 1) | (normal < f_min))
    lost_at = f"; first below it at t = {_at(m, lost[0], 1):.4g} s" if len(lost) else ""
    contact = Tolerance(f_min, f"no lift-off: the analytic model keeps the shell on the floor, so the floor contact "
                               f"must persist at every MuJoCo step with a positive normal force; limit "
                               f"{CONTACT_FRACTION:g} x the weight (M_s + M_u) g = {weight:.3g} N, far above the "
                               f"solver's force resolution (min at t = {_at(m, i_min, 1):.4g} s{lost_at})", "min")
    mu = float(m.meta["friction"][0])
    touching = normal > 0
    ratio = tangential[touching] / normal[touching] if touching.any() else np.array([np.inf])
    i_ratio = int(np.flatnonzero(touching)[np.argmax(ratio)]) if touching.any() else 0
    cone = Tolerance((1 - CONE_MARGIN) * mu, f"friction within the cone: |F_t| / N of the floor contact "
                                             f"(mj_contactForce) below (1 - {CONE_MARGIN:g}) mu, mu = {mu:g} (the "
                                             "noslip solver holds the contact until the required friction reaches "
                                             f"mu N; the margin flags runs about to slip) (max at t = "
                                             f"{_at(m, i_ratio, 1):.4g} s)")
    slip = m["slip_speed"][1:]
    v_slip = TRACK_AIM.limit / t_final
    rolling = Tolerance(v_slip, f"rolling without slip: the mean slip speed of the shell point at the contact, i.e. "
                                f"its slip distance int |v_slip| dt / T, must stay below the {TRACK_AIM.limit:g} m "
                                f"track aim over the {t_final:g} s run (budget / duration); a "
                                "shell that slides on the floor leaves the analytic model (peak "
                                f"{slip.max():.3g} m/s at t = {_at(m, int(np.argmax(slip)), 1):.4g} s)")
    side = m["side_slip_rate"][1:]
    w_side = TRACK_AIM.limit / (params.shell_radius * t_final)
    device = Tolerance(w_side, f"side slip within bound: the no-side-slip damper (kv = {params.side_slip_damping:g} "
                               f"N m s/rad) lets the cart roll sideways at |w_ux|; its mean over the run times rho T "
                               f"is the cart's accumulated sideways offset, which must stay below the "
                               f"{TRACK_AIM.limit:g} m budget (peak {side.max():.3g} rad/s at t = "
                               f"{_at(m, int(np.argmax(side)), 1):.4g} s)")
    return [_value(PREMISE, MUJOCO, "floor_contact_normal_force_min_N", float(normal.min()) if len(normal) else 0.0,
                   contact, True),
            _value(PREMISE, MUJOCO, "tangential_to_normal_force_ratio_max", float(np.max(ratio)), cone, True),
            _value(PREMISE, MUJOCO, "contact_slip_speed_mean_m_s", float(slip.mean()), rolling, True),
            _value(PREMISE, MUJOCO, "side_slip_rate_mean_rad_s", float(side.mean()), device, True)]


def device_comparisons(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """Constraint violations of the MuJoCo model and the start protocol's residuals (informational)."""
    m = runs[MUJOCO]
    settle = m.meta["settle"]
    side_angle = float(np.sum(m["side_slip_rate"][1:]) * m.meta["timestep"])
    rows = [
        ("side_slip_rate_max_rad_s", m["side_slip_rate"].max(),
         f"|w_ux| of the cart (no-side-slip damper kv={params.side_slip_damping:g} N m s/rad)"),
        ("side_slip_angle_abs_integral_rad", side_angle, "integral of |w_ux| dt; cart lateral offset <= rho * this"),
        ("spin_rate_max_rad_s", m["spin_rate"].max(), "|w_sz| (torsional friction + noslip)"),
        ("contact_slip_speed_max_m_s", m["slip_speed"][1:].max(), "horizontal speed of the shell point at the contact"),
        ("penetration_max_m", m["penetration"].max(), "rolling radius is rho - penetration/2"),
        ("start_side_slip_preload_rad_s", abs(m.meta["side_slip_preload"]),
         "initial |w_ux| that makes the damper carry its constraint torque at t = 0 "
         "(preload_side_slip_damper); 0 when the cart hangs straight"),
        ("settle_drift_m", settle["drift_m"],
         f"horizontal drift of the shell during the {SETTLE} s zero-input settle (then reset to 0)"),
        ("settle_residual_speed_max_m_s", settle["speed"],
         "max |shell velocity| at the end of the zero-input settle, zeroed at t = 0"),
        ("settle_residual_rate_max_rad_s", settle["rate"],
         "max |angular rate| (shell, cart) at the end of the settle, zeroed at t = 0"),
    ]
    return [_value("constraint", MUJOCO, metric, v, Tolerance(None, note), wall=m.wall_s)
            for metric, v, note in rows]
