"""The Sphericle's scenarios and tolerances (each tolerance a :class:`Tolerance` with its reason).

Scenarios
---------
straight   : smooth u_f pulse, u_tau = 0; shell position, angular velocity, cart pitch;
             the same input scaled to 0.1 also against the linearized longitudinal model.
turning    : forward pulse then a u_tau step, 10 s of 3D nonholonomic motion through
             large shell rotations and the (u, v, psi) chart pole; floor track,
             quasi-velocities, orientations, the printed-N variant, and (a study) the
             convergence of the track error with the MuJoCo timestep.
kinematic  : slow motion; the kinematic model (eq. 3, global form) fed with the cart's
             measured u1 = -rho w_uy and absolute heading rate; shell position and orientation.
free_swing : no input, cart released tilted; energy conservation on both sides.

Protocol: zero-order hold with the hold period :data:`PERIOD` (an integer number of
MuJoCo steps); open-loop inputs sampled at period midpoints (one law object of
:mod:`crossval.core.signals` feeds both sides); the analytic integrator (DOP853,
rtol 1e-10) is restarted at each boundary with the held value.

Tolerances
----------
Integrator error: implicitfast is first order, the global error of a smooth
observable is c(t) dt. Rather than constants c measured once for the default
parameters (they change with the parameters: a 4 kg cart doubles the energy-drift
constant), every dt-limited comparison runs the same MuJoCo scenario a second time
at 2 dt (step doubling, on its own copy of the model) and uses the a-posteriori
estimate  est = max_t |obs(2 dt) - obs(dt)| = max_t |c(t)| dt (1 + O(dt))
(:func:`crossval.core.metrics.step_doubling_estimate`, order 1). Over dt = 1e-3 ...
1e-4 s the error/dt constants are constant to 2 %, so the measured difference to the
analytic model equals est to ~2 % when the models agree; the tolerance
1.5 (est + floor) fails a modelling error >= ~0.5 c dt or a loss of first-order
convergence. For the default model the computed tolerances are no larger than the
former fixed constants :data:`DEFAULT_MODEL_TOL` (checked by the tests). These
tolerances are computed from the run, but they are physical bounds: the truncation
error of the integrator.

Contact floor (does not scale with dt, so step doubling cannot see it): the
penetration delta (measured, ~7.4e-7 m) makes the rolling radius rho - delta/2; it
enters the effective inertia squared (M r^2), a relative perturbation
rel = 2 (delta / 2) / rho = delta / rho (~4.9e-6) of the dynamics; floor =
rel x max |observable| (distance, rates: |w|, orientations: total rotation).
Energy: floor = the damper's dissipation kv int w_ux^2 dt, measured.

Sharp check: the step-doubling records have a blind band (the difference to the
analytic model is |E_model + c dt| with est ~ c dt, so a model error anywhere in about
[-0.5, +2.5] c dt passes). The analytic model is therefore also judged against the
Richardson-extrapolated MuJoCo result 2 obs(dt) - obs(2dt) (candidate
``mujoco(richardson)``, :func:`crossval.core.metrics.richardson`; orientations by
R_a R_b^T R_a). With e(dt) = c1 dt + c2 dt^2 its residual is 2 (k - 1) est, k =
c(2dt)/c(dt); measured k - 1 <= 2 % (record ``track_error_constant_spread_rel``), so the
residual is <= 0.04 est; 0.1 est leaves 2.5x. The contact floor enters with 1.5, here
as rel x the total variation of the observable (path length, sum |d nu|, total
rotation): a relative perturbation of the dynamics accumulates along the motion.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Mapping

import numpy as np

from analytic.sphericle.params import Params
from crossval.core.contract import Scenario
from crossval.core.records import Tolerance
from crossval.core.signals import InputLaw, OpenLoop, SineSquaredPulse, Step, Zero

NAME = "sphericle"
PERIOD = 0.01          # s, hold period (ZOH)
CONVERGENCE_STEPS = (1e-3, 5e-4, 2.5e-4, 1e-4)   # s, extra MuJoCo timesteps of the study
TRACK_WINDOW = 8.0     # s, the first 8 s of the turning run: where our track aim was first stated
SMALL_INPUT = 0.1      # the straight run's input scaled for the linear longitudinal model

#: initial shell orientation of the turning run: chosen (from an analytic run started
#: at R_s = I) so that the contact point passes through the pole v = +pi/2 of the
#: (u, v, psi) chart at t = 6 s; the shell is isotropic, so this is a relabelling of the
#: shell only and the same motion, now through the chart singularity.
TURNING_SHELL_QUAT0 = (0.82675682, -0.55436988, 0.0, 0.09564098)
FREE_SWING_TILT = (0.3, 0.2, 0.0)   # initial cart roll, pitch, yaw [rad]

STEP_DOUBLING_FACTOR = 1.5
RICHARDSON_EST_FACTOR = 0.1
FLOOR_FACTOR = 1.5

TRACK_AIM = Tolerance(1e-4, "our aim: the floor tracks agree within 1e-4 m, a part in 10^4 of the turning run's "
                            "travel, so that the comparison sees modelling errors far below the robot's size; "
                            "implicitfast is first order, the error is c dt with c = 1.55 m/s over the whole "
                            "10 s (0.69 m/s over the first 8 s): 7.8e-5 m at the MJCF's 5e-5 s")
CONVERGENCE_ORDER = Tolerance(0.9, "implicitfast is first order: slope of log error vs log dt >= 0.9", "min")
ANALYTIC_ENERGY = Tolerance(1e-8, "DOP853 rtol 1e-10 over 500 restarts")
PRINTED_N_DETECTED = Tolerance(100 * TRACK_AIM.limit,
                               "deliberately wrong variant (N_i(j,j) = 0 as printed): its track difference "
                               "must exceed 100x the aim, i.e. the comparison detects the erratum", "min")

#: The former fixed tolerances (1.5 c dt with c measured on the default model at
#: dt = 1e-4 s); the computed tolerances must not exceed them for that model (at the MJCF's
#: 5e-5 s the integrator's part of them halves, the contact floor stays).
DEFAULT_MODEL_TOL = {
    ("turning", "shell_angvel_max_abs_rad_s"): 8.5e-4,
    ("turning", "cart_relrate_max_abs_rad_s"): 2.8e-4,
    ("turning", "shell_orientation_max_rad"): 7.2e-4,
    ("turning", "cart_orientation_max_rad"): 8.5e-4,
    ("straight", "shell_x_max_abs_m"): 1.5e-5,
    ("straight", "shell_angvel_max_abs_rad_s"): 1e-5,
    ("straight", "cart_pitch_max_abs_rad"): 2.3e-5,
    ("free_swing", "energy_rel_drift_mujoco"): 9.8e-4,
}


def step_doubling(est: float, floor: float) -> Tolerance:
    """1.5 (step-doubling estimate + contact floor): see the module docstring."""
    return Tolerance(STEP_DOUBLING_FACTOR * (est + floor),
                     f"tol = {STEP_DOUBLING_FACTOR:g} (step-doubling est {est:.3g} + contact floor {floor:.3g}): "
                     "first-order integrator error bound |obs(2dt) - obs(dt)| measured on this model; a weak check "
                     "(a model error up to ~0.5 c dt passes): the sharp one is the mujoco(richardson) record")


def richardson(est: float, floor: float, note: str = "") -> Tolerance:
    """0.1 x step-doubling estimate + 1.5 x contact floor: see the module docstring."""
    reason = (f"tol = {RICHARDSON_EST_FACTOR:g} x step-doubling est {est:.3g} + {FLOOR_FACTOR:g} x contact floor "
              f"{floor:.3g}: residual of the dt -> 0 extrapolation 2 obs(dt) - obs(2dt)")
    return Tolerance(RICHARDSON_EST_FACTOR * est + FLOOR_FACTOR * floor, "; ".join(x for x in (reason, note) if x))


def with_note(tol: Tolerance, note: str) -> Tolerance:
    """The tolerance with a note appended to its reason."""
    return Tolerance(tol.limit, "; ".join(x for x in (tol.reason, note) if x), tol.bound)


def plain(tol: Tolerance) -> Tolerance:
    """The tolerance with its limit as a Python float (a numpy limit would make ``passed`` a numpy bool)."""
    return tol if tol.limit is None else Tolerance(float(tol.limit), tol.reason, tol.bound)


def informational(note: str = "") -> Tolerance:
    """No limit: a reported figure (its reason says what it is)."""
    return Tolerance(None, note or "informational")


@dataclass
class Scaled:
    """An input law with every channel scaled by ``factor`` (the small-input run)."""

    law: InputLaw
    factor: float

    @property
    def names(self):
        return self.law.names

    @property
    def period(self) -> float:
        return self.law.period

    @property
    def feedback(self) -> bool:
        return self.law.feedback

    def reset(self) -> None:
        self.law.reset()

    def __call__(self, k: int, t: float, observation: Mapping[str, float]) -> np.ndarray:
        return self.factor * np.asarray(self.law(k, t, observation), float)


def _open_loop(forward, turn):
    return partial(OpenLoop, {"drive_forward": forward, "drive_turn": turn}, PERIOD)


def scenarios(params: Params, quick: bool = False) -> dict[str, Scenario]:
    """The four scenarios (``quick`` changes the sides, not the scenarios)."""
    q = TURNING_SHELL_QUAT0
    roll, pitch, yaw = FREE_SWING_TILT
    out = [
        Scenario("straight", 6.0, PERIOD, _open_loop(SineSquaredPulse(1.0, 1.0), Zero()),
                 "1 N sin^2 forward pulse over 1 s, coasting to 6 s; and the same input x 0.1 "
                 "against the linear longitudinal model"),
        Scenario("turning", 10.0, PERIOD, _open_loop(SineSquaredPulse(1.2, 1.0), Step(5e-4, 1.0)),
                 "1.2 N forward pulse over 1 s, then a 5e-4 N m turning step; 10 s through the chart pole",
                 {"shell_qw": q[0], "shell_qx": q[1], "shell_qy": q[2], "shell_qz": q[3]}),
        Scenario("kinematic", 10.0, PERIOD, _open_loop(SineSquaredPulse(0.15, 3.0), Step(2e-4, 1.0)),
                 "slow drive (0.15 N over 3 s, 2e-4 N m turning from 1 s) for the kinematic model"),
        Scenario("free_swing", 5.0, PERIOD, _open_loop(Zero(), Zero()),
                 "no input, cart released at roll 0.3, pitch 0.2 rad; 5 s",
                 {"cart_roll": roll, "cart_pitch": pitch, "cart_yaw": yaw}),
    ]
    return {s.name: s for s in out}


def free_swing_energy_scale(params: Params) -> float:
    """Initial swing energy M_u g l (1 - cos roll cos pitch) of the free swing [J]."""
    roll, pitch, _ = FREE_SWING_TILT
    return params.cart_mass * params.gravity * params.pendulum_length * (1 - np.cos(roll) * np.cos(pitch))
