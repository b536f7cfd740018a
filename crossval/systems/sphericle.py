"""Cross-validation of the Sphericle: analytic models (analytic.sphericle) vs MuJoCo.

Scenarios
---------
straight   : smooth u_f pulse, u_tau = 0; shell position, angular velocity, cart pitch;
             small-input variant also against the linearized longitudinal model.
turning    : forward pulse then a u_tau step, 10 s of 3D nonholonomic motion through
             large shell rotations; floor track, quasi-velocities, orientations, and the
             convergence of the track error with the MuJoCo timestep.
kinematic  : slow motion; the kinematic model (eq. 3, global form) fed with the cart's
             measured u1 = -rho w_uy, u2 = w_uz; shell position and orientation.
free_swing : no input, cart released tilted; energy conservation on both sides.

Protocol: zero-order hold with control period PERIOD = 0.01 s (an integer number of
MuJoCo steps); open-loop inputs sampled at period midpoints; the analytic integrator
(DOP853, rtol 1e-10) is restarted at each boundary with the held value. MuJoCo runs
the MJCF exactly as loaded; only the timestep-convergence study changes
``opt.timestep`` (on its own copy of the model, reported as such).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from analytic.sphericle import dynamics as dyn
from analytic.sphericle import kinematics as kin
from analytic.sphericle import linear as lin
from analytic.sphericle import paper
from analytic.sphericle.derivation import PARAM_NAMES, kane_at, quadratic_coefficients
from analytic.sphericle.params import Params
from analytic.sphericle.rotations import (cart_chart, cart_rotation, quat_mul, quat_to_mat,
                                          rotation_angle, mat_to_quat, quats_to_mats, shell_chart,
                                          shell_rotation)
from crossval.errors import SimulationError
from crossval.mjcf import check_data, load_model
from crossval.records import CaseRecord, Erratum, ReportSection, judge

NAME = "sphericle"
DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "models_xml" / "sphericle.xml"
SCENARIOS = ("straight", "turning", "kinematic", "free_swing")

#: names an MJCF must have to be recognised as a sphericle (registry interface)
REQUIRED_NAMES = {"body": ("shell", "cart"), "actuator": ("drive_forward", "drive_turn", "no_side_slip")}

PERIOD = 0.01          # s, control period (ZOH)
SETTLE = 0.2           # s, MuJoCo settles its contact penetration before t = 0
CONVERGENCE_STEPS = (1e-3, 5e-4, 2.5e-4)   # s, extra MuJoCo timesteps of the study

# ----------------------------------------------------------------------------
# Tolerances, each with its reason.
# Integrator error: implicitfast is first order, the global error of a smooth
# observable is c(t) dt. Rather than constants c measured once for the default
# parameters (they change with the parameters: a 4 kg cart doubles the energy-drift
# constant), every dt-limited comparison runs the same MuJoCo scenario a second time
# at 2 dt (step doubling, on its own copy of the model) and uses the a-posteriori
# estimate  est = max_t |obs(2 dt) - obs(dt)| = max_t |c(t)| dt (1 + O(dt)).
# Over dt = 1e-3 ... 1e-4 s the error/dt constants are constant to 2 % (notes), so
# the measured difference to the analytic model equals est to ~2 % when the models
# agree; the tolerance 1.5 (est + floor) fails a modelling error >= ~0.5 c dt or a
# loss of first-order convergence, exactly as the former fixed 1.5 c dt did (for the
# default model the computed tolerances are no larger than those constants:
# DEFAULT_MODEL_TOL, checked by the tests). These tolerances are computed from the
# run, but they are physical bounds: the truncation error of the integrator.
# Contact floor (does not scale with dt, so step doubling cannot see it): the
# penetration delta (measured, ~7.4e-7 m) makes the rolling radius rho - delta/2;
# it enters the effective inertia squared (M r^2), a relative perturbation
# rel = 2 (delta / 2) / rho = delta / rho (~4.9e-6) of the dynamics; floor =
# rel x max |observable| (x: distance, rates: |w|, orientations: total rotation).
# Measured: the dt -> 0 (Richardson) residual of the straight roll's shell angular
# velocity is 0.99 rel |w|max, and 0.95 rel |w|max with solref 4 ms (4x the
# penetration): it is this floor, and it dominates that one comparison. Other violations are smaller still: contact
# slip < 1e-7 m/s, spin ~1e-9 rad/s while driving; side-slip |w_ux| < 1e-6 rad/s.
# Energy: floor = the damper's dissipation kv int w_ux^2 dt, measured.
# ----------------------------------------------------------------------------
STEP_DOUBLING_FACTOR = 1.5
# Sharp check (the step-doubling records above have a blind band: the difference to
# the analytic model is |E_model + c dt| with est ~ c dt, so a model error E_model
# anywhere in about [-0.5, +2.5] c dt passes; they mainly check MuJoCo's first-order
# self-consistency). The analytic model is therefore also judged against the
# Richardson-extrapolated MuJoCo result 2 obs(dt) - obs(2dt) (candidate
# "mujoco(richardson)"). With e(dt) = c1 dt + c2 dt^2 its residual is -2 c2 dt^2, i.e.
# 2 (k - 1) est with k = c(2dt)/c(dt) the drift of the error constant between dt and
# 2 dt; measured k - 1 <= 2 % (track error/dt over the sweep 1e-3 .. 1e-4 s, recorded
# as error_constant_spread), so the residual is <= 0.04 est; 0.1 est leaves 2.5x. The
# contact floor (not removed by extrapolation, it does not scale with dt) enters with
# 1.5, but here as rel x the total variation of the observable (path length, sum
# |d nu|, total rotation) rather than rel x its max: a relative perturbation rel of the
# dynamics accumulates along the motion (phase drift of the free swing's oscillation).
# Measured: the free swing's Richardson residual is independent of dt (8.0e-6 m /
# 1.1e-4 rad/s from the pairs (2e-4, 4e-4), (1e-4, 2e-4), (5e-5, 1e-4) s), independent
# of kv (1e5 .. 1e7) and noslip iterations, and 3.9x larger with solref 4 ms (4.0x the
# penetration): it is the contact floor, and rel x max|nu| under-estimated it ~10x.
RICHARDSON_EST_FACTOR = 0.1
FLOOR_FACTOR = 1.5
RICHARDSON = "mujoco(richardson)"

#: initial shell orientation of the turning run: chosen (from an analytic run started
#: at R_s = I) so that the contact point passes through the pole v = +pi/2 of the
#: (u, v, psi) chart at t = 6 s; the shell is isotropic, so this is a relabelling of the
#: shell only and the same motion, now through the chart singularity.
TURNING_SHELL_QUAT0 = (0.82675682, -0.55436988, 0.0, 0.09564098)

TOL = {
    ("turning", "track_8s_max_abs_m"): (1e-4, "issue aim; first order c*dt with c = 0.69 m/s over 8 s: 6.9e-5 m"),
    ("turning", "convergence_order"): (0.9, "implicitfast is first order: slope of log error vs log dt >= 0.9"),
    ("free_swing", "energy_rel_drift_analytic"): (1e-8, "DOP853 rtol 1e-10 over 500 restarts"),
}

#: The former fixed tolerances (1.5 c dt with c measured on the default model at
#: dt = 1e-4 s); the computed tolerances must not exceed them for that model.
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


# ----------------------------------------------------------------------------
# Input signals (one object feeds both sides)
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Pulse:
    """u(t) = amp * sin^2(pi (t - t0) / width) on [t0, t0 + width], else 0."""
    amp: float
    t0: float
    width: float

    def __call__(self, t):
        t = np.asarray(t, float)
        s = np.clip((t - self.t0) / self.width, 0.0, 1.0)
        return self.amp * np.sin(np.pi * s) ** 2


@dataclass(frozen=True)
class Step:
    """u(t) = amp for t >= t0."""
    amp: float
    t0: float

    def __call__(self, t):
        return np.where(np.asarray(t, float) >= self.t0, self.amp, 0.0)


@dataclass(frozen=True)
class Signal:
    """Inputs (u_f [N], u_tau [N m]) as functions of time; ZOH at period midpoints."""
    forward: object
    turn: object
    duration: float

    def held(self, period: float = PERIOD) -> np.ndarray:
        n = int(round(self.duration / period))
        tm = (np.arange(n) + 0.5) * period
        return np.column_stack([self.forward(tm), self.turn(tm)])


def _zero(t):
    return np.zeros_like(np.asarray(t, float))


SIGNALS = {
    "straight": Signal(Pulse(1.0, 0.0, 1.0), _zero, 6.0),
    "straight_small": Signal(Pulse(0.1, 0.0, 1.0), _zero, 6.0),
    "turning": Signal(Pulse(1.2, 0.0, 1.0), Step(5e-4, 1.0), 10.0),
    "kinematic": Signal(Pulse(0.15, 0.0, 3.0), Step(2e-4, 1.0), 10.0),
}


# ----------------------------------------------------------------------------
# MuJoCo side
# ----------------------------------------------------------------------------
@dataclass
class MujocoRun:
    """MuJoCo samples; ``states`` at period boundaries in the analytic layout."""
    time: np.ndarray
    states: np.ndarray
    u1u2: np.ndarray            # per-period mean of (-rho w_uy, w_uz) (odometry)
    side_slip_rate: np.ndarray  # |w_ux| per step [rad/s]
    spin_rate: np.ndarray       # |w_sz| per step [rad/s]
    slip_speed: np.ndarray      # horizontal contact-point speed per step [m/s]
    penetration: np.ndarray     # per step [m]
    energy: np.ndarray          # mechanical energy at boundaries [J]
    timestep: float
    wall_s: float
    settle: dict                # end-of-settle residuals (see _settle_check)
    side_slip_preload: float    # initial w_ux of the damper preload [rad/s]


def _ids(model):
    return model.body("shell").id, model.body("cart").id, model.actuator("drive_forward").id, \
        model.actuator("drive_turn").id


def _state_from(qpos, qvel) -> np.ndarray:
    """Analytic-layout state from MuJoCo qpos (11) / qvel (9)."""
    s = np.empty(14)
    s[:2] = qpos[:2]
    s[2:6] = qpos[3:7]
    s[6:10] = quat_mul(qpos[3:7], qpos[7:11])        # cart world = shell (x) ball
    w = quat_to_mat(qpos[3:7]) @ qvel[3:6]          # free joint: local angular velocity
    s[10:12] = w[:2]
    s[12:14] = qvel[7:9]                            # ball joint: relative, cart frame
    return s


def _mechanical_energy(model, params, qpos, qvel) -> float:
    """T + V of the MuJoCo state from its own coordinates (shell + cart, incl. the
    vertical shell motion and the side slip the analytic model forbids)."""
    shell, cart, _, _ = _ids(model)
    rs = quat_to_mat(qpos[3:7])
    ru = rs @ quat_to_mat(qpos[7:11])
    w_s = rs @ qvel[3:6]
    w_u = w_s + ru @ qvel[6:9]
    d = ru @ model.body_ipos[cart]
    v_u = qvel[0:3] + np.cross(w_u, d)
    wb = ru.T @ w_u
    g = params.gravity
    t = (0.5 * model.body_mass[shell] * qvel[0:3] @ qvel[0:3] + 0.5 * params.shell_inertia * w_s @ w_s
         + 0.5 * model.body_mass[cart] * v_u @ v_u + 0.5 * wb @ (model.body_inertia[cart] * wb))
    v = g * (model.body_mass[shell] * qpos[2] + model.body_mass[cart] * (qpos[2] + d[2]))
    return float(t + v)


def run_mujoco(model: mujoco.MjModel, path, params: Params, inputs: np.ndarray,
               cart_quat0=None, period: float = PERIOD, shell_quat0=None) -> MujocoRun:
    """Settle, then run with ``inputs`` held per period; raise on any MuJoCo warning.

    ``cart_quat0``: initial ball-joint quaternion (cart relative to the shell);
    ``shell_quat0``: initial shell orientation (world). The shell is an isotropic
    sphere, so its orientation is a label only (it does not enter the dynamics); the
    cart's world orientation is kept when the shell is relabelled.
    """
    dt = model.opt.timestep
    nsub = int(round(period / dt))
    if abs(nsub * dt - period) > 1e-12 * period:
        raise SimulationError(path, f"control period {period} s is not a multiple of timestep {dt} s")
    data = mujoco.MjData(model)
    _, _, a_f, a_t = _ids(model)
    for a, col in ((a_f, 0), (a_t, 1)):
        lo, hi = model.actuator_ctrlrange[a]
        if model.actuator_ctrllimited[a] and (inputs[:, col].min() < lo or inputs[:, col].max() > hi):
            raise SimulationError(path, f"input {col} leaves the ctrlrange [{lo}, {hi}] of actuator {a}: "
                                        "MuJoCo would clamp it and the two sides would see different inputs")
    # start protocol: settle the contact at zero input, then reset to rest (t = 0)
    data.ctrl[:] = 0.0
    for _ in range(int(round(SETTLE / dt))):
        mujoco.mj_step(model, data)
    check_data(model, data, path)
    settle = _settle_check(model, data, path, params)
    data.qvel[:] = 0.0
    data.qpos[:2] = 0.0
    if cart_quat0 is not None:
        data.qpos[7:11] = cart_quat0
    if shell_quat0 is not None:
        cart_world = quat_mul(data.qpos[3:7], data.qpos[7:11])
        qs = np.asarray(shell_quat0, float) / np.linalg.norm(shell_quat0)
        data.qpos[3:7] = qs
        data.qpos[7:11] = quat_mul(qs * [1, -1, -1, -1], cart_world)
    data.time = 0.0
    preload = preload_side_slip_damper(model, data, path)
    n = len(inputs)
    qp = np.empty((n * nsub + 1, model.nq))
    qv = np.empty((n * nsub + 1, model.nv))
    qp[0], qv[0] = data.qpos, data.qvel
    t0 = time.perf_counter()
    i = 0
    for k in range(n):
        data.ctrl[a_f], data.ctrl[a_t] = inputs[k]
        for _ in range(nsub):
            mujoco.mj_step(model, data)
            i += 1
            qp[i], qv[i] = data.qpos, data.qvel
        if k % 100 == 99:
            check_data(model, data, path)
    check_data(model, data, path)
    wall = time.perf_counter() - t0
    b = np.arange(0, n * nsub + 1, nsub)
    states = np.array([_state_from(qp[j], qv[j]) for j in b])
    rho = params.shell_radius
    u1u2 = np.column_stack([(-rho * qv[1:, 7]).reshape(n, nsub).mean(1), qv[1:, 8].reshape(n, nsub).mean(1)])
    # constraint violations at every step
    w_world = _world_omega(qp[:, 3:7], qv[:, 3:6])
    pen = rho - qp[:, 2]
    arm = -(rho - pen / 2)                        # contact point below the centre
    vc = qv[:, 0:3] + np.cross(w_world, np.column_stack([0 * pen, 0 * pen, arm]))
    energy = np.array([_mechanical_energy(model, params, qp[j], qv[j]) for j in b])
    return MujocoRun(b * dt, states, u1u2, np.abs(qv[:, 6]), np.abs(w_world[:, 2]),
                     np.hypot(vc[:, 0], vc[:, 1]), pen, energy, dt, wall, settle, preload)


#: settle acceptance: residual vertical speed of the shell after SETTLE [m/s]. With the
#: contact's time constant (2 ms) it leaves a penetration error < 2e-7 m, below the
#: static penetration (7.4e-7 m) that the settle is there to establish.
SETTLE_MAX_VZ = 1e-4


def _settle_check(model, data, path, params) -> dict:
    """Residuals of the zero-input settle; raise if the shell is not resting on the floor."""
    if data.ncon != 1:
        raise SimulationError(path, f"after the {SETTLE} s settle at zero input there are {data.ncon} "
                                    "contacts; the shell must rest on the floor with exactly one contact "
                                    "(is it resting at z = rho, do other geoms collide?)")
    vz = float(abs(data.qvel[2]))
    if vz > SETTLE_MAX_VZ:
        raise SimulationError(path, f"the shell has not settled after {SETTLE} s at zero input: vertical "
                                    f"speed {vz:.3g} m/s > {SETTLE_MAX_VZ:g} (does it start resting on the floor?)")
    return dict(drift_m=float(np.hypot(*data.qpos[:2])), speed=float(np.abs(data.qvel[:3]).max()),
                rate=float(np.abs(data.qvel[3:]).max()), vz=vz,
                penetration_m=float(params.shell_radius - data.qpos[2]))


def preload_side_slip_damper(model, data, path, max_iter: int = 20) -> float:
    """Set the cart's initial side-slip rate w_ux so that the damper already carries its
    constraint torque at t = 0; return that w_ux [rad/s].

    Why: the no-side-slip device is a damper, tau = -kv w_ux. Released from rest
    (w_ux = 0) it carries no torque in the first step, and implicitfast's implicit
    damping enters only the velocity update, not the constraint (contact) solve. So
    in the first steps the floor friction is computed as if the cart could roll
    sideways freely: it is too small (1.7 N instead of 3.9 N after a tilted release)
    and the contact slips, up to 7.3e-4 m/s for ~3 ms, until the damper torque has
    built up over ~10 steps. An ideal constraint carries its torque from t = 0; the
    damper does so at its steady side-slip rate w_ux = -tau/kv (~6e-7 rad/s for the
    free swing, 0 when the cart hangs straight). That rate is the fixed point of one
    zero-input MuJoCo step, w -> w_ux(after the step), found by secant iteration
    (the map is affine to round-off); only qvel[w_ux] of the initial state changes.
    """
    import copy
    dof = model.jnt_dofadr[model.joint("cart_ball").id]

    def step_from(w):
        d = copy.copy(data)
        d.qvel[dof] = w
        mujoco.mj_step(model, d)
        return float(d.qvel[dof])

    w0, f0 = 0.0, step_from(0.0)
    w1 = f0
    for _ in range(max_iter):
        f1 = step_from(w1)
        g0, g1 = f0 - w0, f1 - w1
        if abs(g1) <= 1e-9 * abs(w1) + 1e-15:
            data.qvel[dof] = w1
            return w1
        if g1 == g0:
            break
        w0, f0, w1 = w1, f1, w1 - g1 * (w1 - w0) / (g1 - g0)
    raise SimulationError(path, "the side-slip damper preload did not converge (fixed point of one step)")


def _world_omega(quats, w_local):
    """Rotate local angular velocities to the world."""
    return np.einsum("nij,nj->ni", quats_to_mats(quats), w_local)


# ----------------------------------------------------------------------------
# Comparisons
# ----------------------------------------------------------------------------
def _orientation_errors(sa, sb):
    rs = np.array([rotation_angle(quat_to_mat(a), quat_to_mat(b)) for a, b in zip(sa[:, 2:6], sb[:, 2:6])])
    ru = np.array([rotation_angle(quat_to_mat(a), quat_to_mat(b)) for a, b in zip(sa[:, 6:10], sb[:, 6:10])])
    return rs, ru


def _cart_pitch(states):
    return np.array([cart_chart(quat_to_mat(q))[1] for q in states[:, 6:10]])


def _cart_tilt(states):
    """Angle between the cart's radial axis e3 and the vertical [rad]."""
    return np.array([np.arccos(np.clip(quat_to_mat(q)[2, 2], -1, 1)) for q in states[:, 6:10]])


def _rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def _rec(scenario, reference, candidate, metric, value, wall, note="", tol_key=None, bound="max"):
    tol, reason = TOL.get((scenario, tol_key or metric), (None, ""))
    return judge(NAME, scenario, reference, candidate, metric, value, tol, wall, bound=bound,
                 note="; ".join(x for x in (reason, note) if x))


def _rec_sd(scenario, reference, candidate, metric, value, est, floor, wall, note=""):
    """Record judged against 1.5 (step-doubling estimate + contact floor); see 'Tolerances'."""
    tol = STEP_DOUBLING_FACTOR * (est + floor)
    reason = (f"tol = {STEP_DOUBLING_FACTOR:g} (step-doubling est {est:.3g} + contact floor {floor:.3g}): "
              "first-order integrator error bound |obs(2dt) - obs(dt)| measured on this model; a weak check "
              "(a model error up to ~0.5 c dt passes): the sharp one is the mujoco(richardson) record")
    return judge(NAME, scenario, reference, candidate, metric, value, tol, wall,
                 note="; ".join(x for x in (reason, note) if x))


def run_doubled(path, params, inputs, timestep, cart_quat0=None, shell_quat0=None) -> "MujocoRun":
    """The same MuJoCo run at twice the MJCF timestep, on its own copy of the model."""
    mc = load_model(path)
    mc.opt.timestep = 2.0 * timestep
    return run_mujoco(mc, path, params, inputs, cart_quat0=cart_quat0, shell_quat0=shell_quat0)


def _quat_extrapolate(qa, qb):
    """Richardson for orientations: q_a (x) conj(q_b) (x) q_a, i.e. R_a R_b^T R_a
    (R_a = R* exp(e dt), R_b = R* exp(2 e dt) -> R*, up to O(e^2 dt^2) commutators)."""
    out = np.empty_like(qa)
    for i, (a, b) in enumerate(zip(qa, qb)):
        q = quat_mul(quat_mul(a, b * [1, -1, -1, -1]), a)
        out[i] = q / np.linalg.norm(q)
    return out


def richardson_states(m: "MujocoRun", m2: "MujocoRun") -> np.ndarray:
    """dt -> 0 extrapolation 2 obs(dt) - obs(2 dt) of a MuJoCo run and its step-doubled
    twin (positions, quasi-velocities; orientations by :func:`_quat_extrapolate`)."""
    s = m.states.copy()
    s[:, :2] = 2 * m.states[:, :2] - m2.states[:, :2]
    s[:, 10:14] = 2 * m.states[:, 10:14] - m2.states[:, 10:14]
    s[:, 2:6] = _quat_extrapolate(m.states[:, 2:6], m2.states[:, 2:6])
    s[:, 6:10] = _quat_extrapolate(m.states[:, 6:10], m2.states[:, 6:10])
    return s


def _variation(x) -> float:
    """Total variation max_k sum_t |x_k(t+1) - x_k(t)| of sampled observables (columns)."""
    x = np.asarray(x, float)
    return float(np.abs(np.diff(x, axis=0)).sum(0).max())


def _path_length(xy) -> float:
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def _rec_rich(scenario, metric, value, est, floor, wall, note=""):
    """Analytic model judged against the Richardson-extrapolated MuJoCo result, with
    tol = 0.1 est + 1.5 floor (see 'Tolerances')."""
    tol = RICHARDSON_EST_FACTOR * est + FLOOR_FACTOR * floor
    reason = (f"tol = {RICHARDSON_EST_FACTOR:g} x step-doubling est {est:.3g} + {FLOOR_FACTOR:g} x contact floor "
              f"{floor:.3g}: residual of the dt -> 0 extrapolation 2 obs(dt) - obs(2dt)")
    return judge(NAME, scenario, "analytic:dynamic", RICHARDSON, metric, value, tol, wall,
                 note="; ".join(x for x in (reason, note) if x))


def _rolling_rel(m: "MujocoRun", params) -> float:
    """Contact floor of a run, relative: delta / rho (see 'Tolerances')."""
    return float(m.penetration.max() / params.shell_radius)


def _load(model_path):
    path = Path(model_path) if model_path is not None else DEFAULT_MODEL
    model = load_model(path)
    return path, model, Params.from_model(model, path)


def constraint_records(scenario, m: MujocoRun, params: Params, wall) -> list[CaseRecord]:
    """Constraint violations of the MuJoCo model (informational: no tolerance is
    meaningful beyond 'small against the compared differences', so reported only)."""
    side_angle = float(np.sum(m.side_slip_rate[1:]) * m.timestep)
    return [
        judge(NAME, scenario, "constraint", "mujoco", "side_slip_rate_max_rad_s", m.side_slip_rate.max(), None, wall,
              note=f"|w_ux| of the cart (no-side-slip damper kv={params.side_slip_damping:g} N m s/rad)"),
        judge(NAME, scenario, "constraint", "mujoco", "side_slip_angle_abs_integral_rad", side_angle, None, wall,
              note="integral of |w_ux| dt; cart lateral offset <= rho * this"),
        judge(NAME, scenario, "constraint", "mujoco", "spin_rate_max_rad_s", m.spin_rate.max(), None, wall,
              note="|w_sz| (torsional friction + noslip)"),
        judge(NAME, scenario, "constraint", "mujoco", "contact_slip_speed_max_m_s", m.slip_speed[1:].max(), None, wall,
              note="horizontal speed of the shell point at the contact"),
        judge(NAME, scenario, "constraint", "mujoco", "penetration_max_m", m.penetration.max(), None, wall,
              note="rolling radius is rho - penetration/2"),
        judge(NAME, scenario, "constraint", "mujoco", "start_side_slip_preload_rad_s", abs(m.side_slip_preload),
              None, wall, note="initial |w_ux| that makes the damper carry its constraint torque at t = 0 "
                               "(preload_side_slip_damper); 0 when the cart hangs straight"),
        judge(NAME, scenario, "constraint", "mujoco", "settle_drift_m", m.settle["drift_m"], None, wall,
              note=f"horizontal drift of the shell during the {SETTLE} s zero-input settle (then reset to 0)"),
        judge(NAME, scenario, "constraint", "mujoco", "settle_residual_speed_max_m_s", m.settle["speed"], None, wall,
              note="max |shell velocity| at the end of the zero-input settle, zeroed at t = 0"),
        judge(NAME, scenario, "constraint", "mujoco", "settle_residual_rate_max_rad_s", m.settle["rate"], None, wall,
              note="max |angular rate| (shell, cart) at the end of the settle, zeroed at t = 0"),
    ]


# ---------------------------------------------------------------- scenarios ---
def _scenario_straight(path, model, params, store=None):
    out = []
    sig = SIGNALS["straight"]
    u = sig.held()
    t0 = time.perf_counter()
    m = run_mujoco(model, path, params, u)
    m2 = run_doubled(path, params, u, m.timestep)
    a = dyn.simulate_zoh(params, m.states[0], u, PERIOD)
    wall = time.perf_counter() - t0
    dx = np.abs(a.states[:, :2] - m.states[:, :2]).max(1)
    dnu = np.abs(a.states[:, 10:12] - m.states[:, 10:12]).max(1)
    pitch = _cart_pitch(m.states)
    dpitch = np.abs(_cart_pitch(a.states) - pitch)
    rel = _rolling_rel(m, params)
    est_x = np.abs(m2.states[:, :2] - m.states[:, :2]).max()
    est_w = np.abs(m2.states[:, 10:12] - m.states[:, 10:12]).max()
    est_p = np.abs(_cart_pitch(m2.states) - pitch).max()
    ref, cand = "analytic:dynamic", "mujoco"
    out += [_rec_sd("straight", ref, cand, "shell_x_max_abs_m", dx.max(), est_x,
                    rel * np.abs(m.states[:, :2]).max(), wall),
            judge(NAME, "straight", ref, cand, "shell_x_rms_m", _rms(dx), None, wall),
            _rec_sd("straight", ref, cand, "shell_angvel_max_abs_rad_s", dnu.max(), est_w,
                    rel * np.abs(m.states[:, 10:12]).max(), wall),
            judge(NAME, "straight", ref, cand, "shell_angvel_rms_rad_s", _rms(dnu), None, wall),
            _rec_sd("straight", ref, cand, "cart_pitch_max_abs_rad", dpitch.max(), est_p,
                    rel * np.abs(pitch).max(), wall),
            judge(NAME, "straight", ref, cand, "cart_pitch_rms_rad", _rms(dpitch), None, wall)]
    mr = richardson_states(m, m2)
    out += [_rec_rich("straight", "shell_x_max_abs_m", np.abs(a.states[:, :2] - mr[:, :2]).max(), est_x,
                      rel * _path_length(m.states[:, :2]), wall),
            _rec_rich("straight", "shell_angvel_max_abs_rad_s", np.abs(a.states[:, 10:12] - mr[:, 10:12]).max(),
                      est_w, rel * _variation(m.states[:, 10:12]), wall),
            _rec_rich("straight", "cart_pitch_max_abs_rad", np.abs(_cart_pitch(a.states) - _cart_pitch(mr)).max(),
                      est_p, rel * _variation(pitch[:, None]), wall)]
    out += constraint_records("straight", m, params, wall)
    # small input: linearized longitudinal model (force input) against MuJoCo
    sig_s = SIGNALS["straight_small"]
    us = sig_s.held()
    t0 = time.perf_counter()
    ms = run_mujoco(model, path, params, us)
    xi_lin = simulate_longitudinal(params, us[:, 0])
    xi_mj = longitudinal_state(ms.states, params)
    xi_mj2 = longitudinal_state(run_doubled(path, params, us, ms.timestep).states, params)
    wall = time.perf_counter() - t0
    pitch_max = float(np.abs(xi_mj[:, 0] - xi_mj[:, 1]).max())
    dth = np.abs(xi_lin[:, 0] - xi_mj[:, 0]) * params.shell_radius
    dpi = np.abs((xi_lin[:, 0] - xi_lin[:, 1]) - (xi_mj[:, 0] - xi_mj[:, 1]))
    # tolerance: the neglected terms are relative O(beta^2) (sin b - b ~ b^3/6,
    # centrifugal l b'^2), bound beta_max^2 * signal peak, plus 1.5 x the integrator
    # error estimated by step doubling of this small-pulse run (see 'Tolerances').
    est_th = np.abs(xi_mj2[:, 0] - xi_mj[:, 0]).max() * params.shell_radius
    est_pi = np.abs((xi_mj2[:, 0] - xi_mj2[:, 1]) - (xi_mj[:, 0] - xi_mj[:, 1])).max()
    tol_x = pitch_max ** 2 * np.abs(xi_mj[:, 0]).max() * params.shell_radius + STEP_DOUBLING_FACTOR * est_th
    tol_p = pitch_max ** 3 + STEP_DOUBLING_FACTOR * est_pi
    out += [judge(NAME, "straight", "analytic:linear_longitudinal", "mujoco", "small_shell_x_max_abs_m",
                  dth.max(), tol_x, wall,
                  note=f"0.1 N pulse, |beta|max={pitch_max:.3g} rad; tol = beta_max^2 rho theta_max "
                       f"(linearization) + 1.5 x step-doubling est {est_th:.3g} m (integrator)"),
            judge(NAME, "straight", "analytic:linear_longitudinal", "mujoco", "small_cart_pitch_max_abs_rad",
                  dpi.max(), tol_p, wall, note=f"tol = beta_max^3 (linearization) + 1.5 x step-doubling est "
                                               f"{est_pi:.3g} rad (integrator)")]
    if store is not None:
        store["straight"] = dict(m=m, a=a, ms=ms, xi_lin=xi_lin, xi_mj=xi_mj)
    return out


def longitudinal_state(states, params):
    """xi = [theta, alpha, theta', alpha'] from full states (straight motion along x).

    theta from the contact-point x (x = rho theta), beta = cart pitch, alpha = theta - beta.
    """
    th = states[:, 0] / params.shell_radius
    be = _cart_pitch(states)
    return np.column_stack([th, th - be, states[:, 11], -states[:, 12]])


def simulate_longitudinal(params, u_f, mu_theta=0.0):
    """Exact ZOH discretization of the linear longitudinal (force-input) model."""
    from scipy.linalg import expm
    a, b = lin.longitudinal_numeric(params, mu_theta, "force")
    n = a.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n:] = a * PERIOD, b * PERIOD
    e = expm(big)
    ad, bd = e[:n, :n], e[:n, n:]
    xi = np.zeros((len(u_f) + 1, n))
    for k, uk in enumerate(u_f):
        xi[k + 1] = ad @ xi[k] + (bd * uk).ravel()
    return xi


def _scenario_turning(path, model, params, store=None, quick=False, analytic_params=None):
    out = []
    sig = SIGNALS["turning"]
    u = sig.held()
    t0 = time.perf_counter()
    m = run_mujoco(model, path, params, u, shell_quat0=TURNING_SHELL_QUAT0)
    t_mj = m.wall_s
    m2 = run_doubled(path, params, u, m.timestep, shell_quat0=TURNING_SHELL_QUAT0)
    t1 = time.perf_counter()
    a = dyn.simulate_zoh(analytic_params or params, m.states[0], u, PERIOD)
    t_an = time.perf_counter() - t1
    wall = time.perf_counter() - t0
    ref, cand = "analytic:dynamic", "mujoco"
    track = np.hypot(*(a.states[:, :2] - m.states[:, :2]).T)
    i8 = int(round(8.0 / PERIOD))
    dist8 = float(np.sum(np.hypot(*np.diff(a.states[:i8 + 1, :2], axis=0).T)))
    dnu = np.abs(a.states[:, 10:14] - m.states[:, 10:14])
    es, eu = _orientation_errors(a.states, m.states)
    v_an = np.array([shell_chart(quat_to_mat(q))[1] for q in a.states[:, 2:6]])
    mr = richardson_states(m, m2)
    track_r = np.hypot(*(a.states[:, :2] - mr[:, :2]).T)
    dnu_r = np.abs(a.states[:, 10:14] - mr[:, 10:14])
    es_r, eu_r = _orientation_errors(a.states, mr)
    est_x = np.hypot(*(m2.states[:, :2] - m.states[:, :2]).T)
    rel = _rolling_rel(m, params)
    est_nu = np.abs(m2.states[:, 10:14] - m.states[:, 10:14])
    est_s, est_u = _orientation_errors(m2.states, m.states)
    rot_total = float(np.sum([rotation_angle(quat_to_mat(p), quat_to_mat(q)) for p, q in
                              zip(a.states[:-1, 2:6], a.states[1:, 2:6])]))
    nu_max = np.abs(m.states[:, 10:14]).max(0)
    out += [
        _rec("turning", ref, cand, "track_8s_max_abs_m", track[:i8 + 1].max(), wall,
             note=f"travel over 8 s = {dist8:.3f} m"),
        judge(NAME, "turning", ref, cand, "track_8s_rms_m", _rms(track[:i8 + 1]), None, wall),
        judge(NAME, "turning", ref, cand, "track_10s_max_abs_m", track.max(), None, wall),
        _rec_sd("turning", ref, cand, "shell_angvel_max_abs_rad_s", dnu[:, :2].max(), est_nu[:, :2].max(),
                rel * nu_max[:2].max(), wall),
        judge(NAME, "turning", ref, cand, "shell_angvel_rms_rad_s", _rms(dnu[:, :2]), None, wall),
        _rec_sd("turning", ref, cand, "cart_relrate_max_abs_rad_s", dnu[:, 2:].max(), est_nu[:, 2:].max(),
                rel * nu_max[2:].max(), wall),
        judge(NAME, "turning", ref, cand, "cart_relrate_rms_rad_s", _rms(dnu[:, 2:]), None, wall),
        _rec_sd("turning", ref, cand, "shell_orientation_max_rad", es.max(), est_s.max(), rel * rot_total, wall),
        judge(NAME, "turning", ref, cand, "shell_orientation_rms_rad", _rms(es), None, wall),
        _rec_sd("turning", ref, cand, "cart_orientation_max_rad", eu.max(), est_u.max(), rel * rot_total, wall),
        judge(NAME, "turning", ref, cand, "cart_orientation_rms_rad", _rms(eu), None, wall),
        judge(NAME, "turning", "analytic:dynamic", "analytic:dynamic", "shell_rotation_total_rad",
              rot_total, None, wall,
              note="total rotation angle of the shell (large rotations exercised)"),
        judge(NAME, "turning", "analytic:dynamic", "analytic:dynamic", "chart_v_max_abs_rad",
              float(np.max(np.abs(v_an))), None, wall,
              note=f"|v| of the (u, v, psi) chart (eq. 1) reached, at t = {np.argmax(np.abs(v_an)) * PERIOD:.2f} s "
                   f"(pi/2 = 1.5708 is the singularity; start v = {v_an[0]:.3f}, TURNING_SHELL_QUAT0)"),
        _rec_rich("turning", "track_8s_max_abs_m", track_r[:i8 + 1].max(), est_x[:i8 + 1].max(),
                  rel * _path_length(m.states[:i8 + 1, :2]), wall),
        _rec_rich("turning", "shell_angvel_max_abs_rad_s", dnu_r[:, :2].max(), est_nu[:, :2].max(),
                  rel * _variation(m.states[:, 10:12]), wall),
        _rec_rich("turning", "cart_relrate_max_abs_rad_s", dnu_r[:, 2:].max(), est_nu[:, 2:].max(),
                  rel * _variation(m.states[:, 12:14]), wall),
        _rec_rich("turning", "shell_orientation_max_rad", es_r.max(), est_s.max(), rel * rot_total, wall),
        _rec_rich("turning", "cart_orientation_max_rad", eu_r.max(), est_u.max(), rel * rot_total, wall),
        judge(NAME, "turning", "timing", "analytic", "analytic_wall_s", t_an, None, t_an),
        judge(NAME, "turning", "timing", "mujoco", "mujoco_wall_s", t_mj, None, t_mj),
    ]
    out += constraint_records("turning", m, params, wall)
    if quick:
        if store is not None:
            store["turning"] = dict(m=m, a=a)
        return out
    # the paper's printed N (no nu_j^2 terms): must be clearly detected by the comparison
    t1 = time.perf_counter()
    a_pn = dyn.simulate_zoh(params, m.states[0], u[:i8], PERIOD, printed_n=True)
    track_pn = np.hypot(*(a_pn.states[:, :2] - m.states[:i8 + 1, :2]).T)
    out.append(judge(NAME, "turning", "analytic:dynamic(printed N)", cand, "track_8s_max_abs_m",
                     track_pn.max(), 100 * TOL[("turning", "track_8s_max_abs_m")][0],
                     time.perf_counter() - t1, bound="min",
                     note="deliberately wrong variant (N_i(j,j) = 0 as printed): its track difference must "
                          "exceed 100x the aim, i.e. the comparison detects the erratum"))
    # convergence against the MuJoCo timestep (study: copies of the model with other dt)
    t0 = time.perf_counter()
    dts, errs = [m.timestep], [track[:i8 + 1].max()]
    for dt in (d for d in CONVERGENCE_STEPS if abs(d - m.timestep) > 1e-12):
        mc = load_model(path)
        mc.opt.timestep = dt
        r = run_mujoco(mc, path, params, u[:i8], shell_quat0=TURNING_SHELL_QUAT0)
        dts.append(dt)
        errs.append(np.hypot(*(a.states[:i8 + 1, :2] - r.states[:, :2]).T).max())
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    wall_c = time.perf_counter() - t0
    for dt, e in sorted(zip(dts, errs)):
        out.append(judge(NAME, "turning", ref, f"mujoco(dt={dt:g})", "track_8s_max_abs_m", e, None, wall_c,
                         note="timestep convergence study"))
    out.append(_rec("turning", ref, "mujoco(dt sweep)", "convergence_order", order, wall_c, bound="min",
                    note=f"least-squares slope of log(track error) vs log(dt) over dt={sorted(dts)}"))
    c_err = np.array(errs) / np.array(dts)
    out.append(judge(NAME, "turning", ref, "mujoco(dt sweep)", "track_error_constant_spread_rel", float(np.ptp(c_err) / c_err.min()),
                     None, wall_c, note="(max - min) / min of track error / dt over the sweep: the stability of the "
                                       "error constant that justifies the Richardson factor 0.1"))
    if store is not None:
        store["turning"] = dict(m=m, a=a, dts=dts, errs=errs, order=order, a_pn=a_pn)
    return out


def _scenario_kinematic(path, model, params, store=None):
    """Kinematic model (eq. 3) fed with the MuJoCo cart's odometry.

    u1 = -rho w_uy (period mean; the wheels' rolling speed on the inner surface),
    u2 = the cart's absolute heading rate (period mean of d yaw/dt, yaw of the cart's x
    axis projected on the floor; w_uz differs from it by the tilt coupling). The
    kinematic model keeps the cart at the bottom; a cart tilted so that its radial
    axis e3 has the horizontal part e3_h puts the contact point rho e3_h away from the
    odometry point. Compared: the raw track (bound rho x tilt), the track corrected by
    -rho (e3_h(t) - e3_h(0)) (exact up to the contact floor), the shell orientation
    (bound: tilt; the rolling holonomy of the offset path is not corrected), and the
    chart form of eq. 3 (g1, g2) against the global integration.
    """
    sig = SIGNALS["kinematic"]
    u = sig.held()
    t0 = time.perf_counter()
    m = run_mujoco(model, path, params, u)
    rho = params.shell_radius
    r_u = quats_to_mats(m.states[:, 6:10])
    yaw = np.unwrap(np.arctan2(r_u[:, 1, 0], r_u[:, 0, 0]))
    e3_h = r_u[:, :2, 2]
    u2 = np.diff(yaw) / PERIOD
    s0 = m.states[0]
    q0 = np.array([s0[0], s0[1], *shell_chart(quat_to_mat(s0[2:6])), yaw[0]])
    k = kin.integrate_global(q0, m.u1u2[:, 0], u2, PERIOD, rho)
    qc = kin.integrate_chart_held(q0, m.u1u2[:, 0], u2, PERIOD, rho)
    wall = time.perf_counter() - t0
    track = np.hypot(*(k["xy"] - m.states[:, :2]).T)
    track_c = np.hypot(*(k["xy"] - (m.states[:, :2] - rho * (e3_h - e3_h[0]))).T)
    es = np.array([rotation_angle(r, quat_to_mat(q)) for r, q in zip(k["R_s"], m.states[:, 2:6])])
    chart_err = max(rotation_angle(shell_rotation(*q[2:5]), r) for q, r in zip(qc, k["R_s"]))
    chart_err_xy = float(np.abs(qc[:, :2] - k["xy"]).max())
    tilt = _cart_tilt(m.states)
    path_len = _path_length(m.states[:, :2])
    floor = _rolling_rel(m, params) * path_len
    # quasi-static error bound: the kinematic model puts the cart at the bottom; a cart
    # tilted by tau displaces the contact point by rho*tau relative to the odometry
    # (exact in the planar case: x = int u1 dt + rho beta); the orientation error is the
    # same angle tau.
    tol_x = 1.5 * rho * tilt.max()
    tol_r = 1.5 * tilt.max()
    ref, cand = "analytic:kinematic(u1,u2 measured)", "mujoco"
    out = [judge(NAME, "kinematic", ref, cand, "track_max_abs_m", track.max(), tol_x, wall,
                 note=f"raw; tol = 1.5 rho * max cart tilt ({tilt.max():.3g} rad): the kinematic model puts the "
                      "cart at the bottom, a tilted cart shifts the contact point by rho e3_h against the odometry "
                      "(1.5: the tilt's maximum need not coincide with the error's)"),
           judge(NAME, "kinematic", ref, "mujoco(tilt-corrected)", "track_max_abs_m", track_c.max(),
                 FLOOR_FACTOR * floor, wall,
                 note=f"MuJoCo contact point minus rho (e3_h(t) - e3_h(0)); tol = {FLOOR_FACTOR:g} x contact floor "
                      f"(delta/rho x path length {path_len:.3f} m = {floor:.3g} m); a 1e-4 relative error in u1 "
                      "gives 4.9e-5 m"),
           judge(NAME, "kinematic", ref, cand, "track_rms_m", _rms(track), None, wall),
           judge(NAME, "kinematic", ref, cand, "shell_orientation_max_rad", es.max(), tol_r, wall,
                 note="tol = 1.5 * max cart tilt (physical bound: the shell orientation lags the odometry by the "
                      "cart's tilt; the rolling holonomy of the offset path is not corrected)"),
           judge(NAME, "kinematic", ref, cand, "shell_orientation_rms_rad", _rms(es), None, wall),
           judge(NAME, "kinematic", "analytic:kinematic(global)", "analytic:kinematic(chart, g1)",
                 "chart_vs_global_orientation_max_rad", chart_err, 1e-8, wall,
                 note=f"eq. 3 integrated in the (u, v, psi) chart with the derived g1, g2 against the quaternion "
                      f"form, same inputs (|v| <= {np.abs(qc[:, 3]).max():.2f}); tol: DOP853 rtol 1e-10 over "
                      f"{len(u)} restarts; xy difference {chart_err_xy:.1e} m"),
           judge(NAME, "kinematic", "mujoco", "mujoco", "cart_tilt_max_rad", tilt.max(), None, wall)]
    out += constraint_records("kinematic", m, params, wall)
    if store is not None:
        store["kinematic"] = dict(m=m, k=k, track=track, es=es)
    return out


FREE_SWING_TILT = (0.3, 0.2, 0.0)   # initial cart roll, pitch, yaw [rad]


def _free_swing_energy_scale(params) -> float:
    """Initial swing energy M_u g l (1 - cos roll cos pitch) of the free swing [J]."""
    roll, pitch, _ = FREE_SWING_TILT
    return params.cart_mass * params.gravity * params.pendulum_length * (1 - np.cos(roll) * np.cos(pitch))


def _scenario_free_swing(path, model, params, store=None, analytic_params=None):
    n = int(round(5.0 / PERIOD))
    u = np.zeros((n, 2))
    q0 = mat_to_quat(cart_rotation(*FREE_SWING_TILT))
    t0 = time.perf_counter()
    m = run_mujoco(model, path, params, u, cart_quat0=q0)
    m2 = run_doubled(path, params, u, m.timestep, cart_quat0=q0)
    pa = analytic_params or params
    a = dyn.simulate_zoh(pa, m.states[0], u, PERIOD)
    wall = time.perf_counter() - t0
    e_an = np.array([dyn.energy(s, pa) for s in a.states])
    scale = _free_swing_energy_scale(params)
    drift_an = float(np.ptp(e_an) / scale)
    drift_mj = float(np.abs(m.energy - m.energy[0]).max() / scale)
    est_e = float(np.abs((m2.energy - m2.energy[0]) - (m.energy - m.energy[0])).max() / scale)
    damper_loss = float(params.side_slip_damping * np.sum(m.side_slip_rate[1:] ** 2) * m.timestep / scale)
    track = np.hypot(*(a.states[:, :2] - m.states[:, :2]).T)
    # sharp comparison of the two sides (the only run with a large cart roll, the one
    # most sensitive to I_ux): against the Richardson-extrapolated MuJoCo result
    mr = richardson_states(m, m2)
    rel = _rolling_rel(m, params)
    e_r = 2 * (m.energy - m.energy[0]) - (m2.energy - m2.energy[0])
    drift_r = float(np.abs(e_r).max() / scale)
    est_x = np.hypot(*(m2.states[:, :2] - m.states[:, :2]).T).max()
    est_nu = np.abs(m2.states[:, 10:14] - m.states[:, 10:14])
    est_s, est_u = _orientation_errors(m2.states, m.states)
    es_r, eu_r = _orientation_errors(a.states, mr)
    dnu_r = np.abs(a.states[:, 10:14] - mr[:, 10:14])
    rot_u = float(np.sum([rotation_angle(quat_to_mat(p), quat_to_mat(q)) for p, q in
                          zip(a.states[:-1, 6:10], a.states[1:, 6:10])]))
    rot_s = float(np.sum([rotation_angle(quat_to_mat(p), quat_to_mat(q)) for p, q in
                          zip(a.states[:-1, 2:6], a.states[1:, 2:6])]))
    out_r = [
        _rec_rich("free_swing", "track_max_abs_m", np.hypot(*(a.states[:, :2] - mr[:, :2]).T).max(), est_x,
                  rel * _path_length(m.states[:, :2]), wall),
        _rec_rich("free_swing", "shell_angvel_max_abs_rad_s", dnu_r[:, :2].max(), est_nu[:, :2].max(),
                  rel * _variation(m.states[:, 10:12]), wall),
        _rec_rich("free_swing", "cart_relrate_max_abs_rad_s", dnu_r[:, 2:].max(), est_nu[:, 2:].max(),
                  rel * _variation(m.states[:, 12:14]), wall),
        _rec_rich("free_swing", "shell_orientation_max_rad", es_r.max(), est_s.max(), rel * rot_s, wall),
        _rec_rich("free_swing", "cart_orientation_max_rad", eu_r.max(), est_u.max(), rel * rot_u, wall,
                  note="floor: rel x total cart rotation"),
        judge(NAME, "free_swing", "mujoco", RICHARDSON, "energy_rel_drift_mujoco", drift_r,
              RICHARDSON_EST_FACTOR * est_e + FLOOR_FACTOR * damper_loss, wall,
              note=f"drift of 2 E(dt) - E(2dt); tol = {RICHARDSON_EST_FACTOR:g} x est {est_e:.3g} + "
                   f"{FLOOR_FACTOR:g} x damper dissipation {damper_loss:.3g}: the extrapolated MuJoCo model conserves "
                   "energy as the analytic one does (the raw record only shows first-order convergence)"),
    ]
    out = out_r + [_rec("free_swing", "analytic:dynamic", "analytic:dynamic", "energy_rel_drift_analytic", drift_an, wall,
                note="max-min of T+V over 5 s / initial swing energy"),
           _rec_sd("free_swing", "mujoco", "mujoco", "energy_rel_drift_mujoco", drift_mj, est_e, damper_loss, wall,
                   note="max |E(t)-E(0)| over 5 s / initial swing energy; floor = damper dissipation "
                        "kv int w_ux^2 dt / swing energy"),
           judge(NAME, "free_swing", "analytic:dynamic", "mujoco", "track_max_abs_m", track.max(), None, wall,
                 note="raw run (judged against the Richardson result instead)")]
    out += constraint_records("free_swing", m, params, wall)
    if store is not None:
        store["free_swing"] = dict(m=m, a=a, e_an=e_an)
    return out


_RUNNERS = {"straight": _scenario_straight, "turning": _scenario_turning,
            "kinematic": _scenario_kinematic, "free_swing": _scenario_free_swing}


def validate_model(model, label) -> None:
    """Raise ModelError (or OutsideAnalyticModel) if ``model`` cannot be cross-validated."""
    Params.from_model(model, label)


def run(model_path=None, scenario=None, quick: bool = False, _store=None) -> list[CaseRecord]:
    """Run one scenario (or all) on the given MJCF; return judged records.

    ``quick`` skips the turning scenario's timestep-convergence study and its
    printed-N variant (used by sweeps over many MJCF variants).
    """
    if scenario is not None and scenario not in SCENARIOS:
        raise ValueError(f"unknown sphericle scenario {scenario!r}; choose from {SCENARIOS}")
    path, model, params = _load(model_path)
    out = []
    for sc in (SCENARIOS if scenario is None else (scenario,)):
        if sc == "turning":
            out += _scenario_turning(path, model, params, _store, quick=quick)
        else:
            out += _RUNNERS[sc](path, model, params, _store)
    return out


# ----------------------------------------------------------------------------
# Errata and derivation checks
# ----------------------------------------------------------------------------
def _paper_assumption(params):
    """The print's assumptions: h = 0, I_ux = I_uy = 0 (found by the comparison)."""
    return params.replace(com_offset=0.0, cart_inertia=(0.0, 0.0, params.cart_inertia[2]))


_ptuple = dyn.param_tuple


def errata(params: Params, n_states: int = 20, seed: int = 0) -> tuple[list[Erratum], list[CaseRecord]]:
    """Compare printed formulas with the derivation at seeded random states."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    pp = _paper_assumption(params)
    P0, Pfull = _ptuple(pp), _ptuple(params)
    ms, is_, mu, rho, iz, g = (params.shell_mass, params.shell_inertia, params.cart_mass,
                               params.shell_radius, params.cart_inertia[2], params.gravity)
    angles = rng.uniform(-1.4, 1.4, size=(n_states, 3))
    err_m = np.zeros((4, 4))
    err_m_full = np.zeros((4, 4))
    err_m_iu = np.zeros((4, 4))          # h = 0 but our full diagonal I_u
    P_iu = _ptuple(params.replace(com_offset=0.0))
    err_g = 0.0
    err_n: dict[str, list[float]] = {}
    diag_max = np.zeros((4, 4))
    scale_n = 0.0
    for al, be, ga in angles:
        r = cart_rotation(al, be, ga)
        mb, _, n2 = kane_at(r, np.zeros(4), P0)
        mbf, _, _ = kane_at(r, np.zeros(4), Pfull)
        err_m_iu = np.maximum(err_m_iu, np.abs(kane_at(r, np.zeros(4), P_iu)[0] - paper.mbar_printed(
            al, be, ga, ms, is_, mu, rho, iz)))
        mp = paper.mbar_printed(al, be, ga, ms, is_, mu, rho, iz)
        err_m = np.maximum(err_m, np.abs(mb - mp))
        err_m_full = np.maximum(err_m_full, np.abs(mbf - mp))
        err_g = max(err_g, np.abs(n2 - paper.gravity_printed(al, be, ga, mu, rho, g)).max())
        c = quadratic_coefficients(lambda nu: kane_at(r, nu, P0)[1])
        scale_n = max(scale_n, np.abs(c).max())
        for key, vals in paper.n_entries_printed(al, be, ga, mu, rho, iz).items():
            i, j, k = int(key[1]) - 1, int(key[3]) - 1, int(key[5]) - 1
            e = [abs(c[i, j, k] - v) for v in vals]
            err_n[key] = [max(x, y) for x, y in zip(err_n.get(key, [0.0] * len(vals)), e)]
        for i in range(4):
            for j in range(4):
                diag_max[i, j] = max(diag_max[i, j], abs(c[i, j, j]))
    m_scale = ms * rho ** 2 + is_
    tol = 1e-12 * m_scale
    rows: list[Erratum] = []

    def row(item, printed, derived, verdict, evidence, source="sec. 3.1"):
        rows.append(Erratum(NAME, source, item, printed, derived, verdict, evidence))

    names = {(0, 0): "M11", (0, 1): "M12", (0, 2): "M13", (0, 3): "M14", (1, 1): "M22", (1, 2): "M23",
             (1, 3): "M24", (2, 2): "M33", (2, 3): "M34", (3, 3): "M44"}
    for (i, j), nm in names.items():
        ok = err_m[i, j] <= tol
        row(f"M-bar {nm}", "as printed (sec. 3.1)", "route A/B, h=0, I_ux=I_uy=0",
            "agrees" if ok else "erratum",
            f"max |derived - printed| = {err_m[i, j]:.2e} kg m^2 at {n_states} seeded random (alpha,beta,gamma); "
            f"with our full I_u and h={params.com_offset:g} m the difference is {err_m_full[i, j]:.3g}")
    iu_entries = [nm for (i, j), nm in names.items() if err_m_iu[i, j] > tol]
    row("M-bar: cart inertia", "only I_uz appears; M33 = M_u rho^2",
        "M33 = M_u (rho-h)^2 + I_uy; I_ux, I_uy enter M11, M12, M13, M22, M23",
        "erratum" if iu_entries and err_m.max() <= tol else "agrees",
        "the printed M-bar matches the derivation exactly only with I_ux = I_uy = 0 (and h = 0), although "
        f"sec. 3 states a general diagonal I_u: with h = 0 and our I_u, entries {', '.join(iu_entries)} differ "
        f"(max {err_m_iu.max():.3g} kg m^2 = I_uy {params.cart_inertia[1]:g} in M33; compare M_u rho^2 = "
        f"{mu * rho ** 2:g})")
    row("gravity n''", "g rho M_u [s6 c7, s7, c6 s7 c8 - s6 s8, 0]", "same with rho -> rho - h",
        "agrees" if err_g <= 1e-12 * mu * g * rho else "erratum",
        f"max difference {err_g:.2e} N m (h = 0)")
    # middle expression -M_u g (k . r_u), k . r_u = rho - rho c6 c7, against the final one
    v_mid = np.array([-mu * g * (rho - rho * np.cos(a_) * np.cos(b_)) for a_, b_, _ in angles])
    v_fin = np.array([-mu * g * rho * np.cos(a_) * np.cos(b_) for a_, b_, _ in angles])
    v_spread = float(np.ptp(v_mid - v_fin))
    row("potential V(q)", "V = -M_u g (k . r_u) = -M_u g rho c6 c7",
        "V = +M_u g (k . r_u) = const - M_u g (rho-h) c6 c7",
        "erratum" if v_spread > 1e-9 * mu * g * rho else "agrees",
        f"typo in the middle term: -M_u g k.r_u and the final expression differ by a non-constant "
        f"(spread {v_spread:.3g} J over the random states; k . r_u = rho - rho c6 c7); the final expression and "
        "n'' are right (n'' printed agrees with +M_u g k.r_u); the sign could also be dropped in the OCR")
    for key in sorted(err_n):
        e = err_n[key]
        best = int(np.argmin(e))
        ok = e[best] <= 1e-12 * max(scale_n, 1e-300) + 1e-15
        variant = "" if len(e) == 1 else f" (OCR variant {best + 1} of {len(e)}; other: {max(e):.2e})"
        row(f"N {key}", "legible print" + variant, "coefficient of nu_j nu_k in n'_i (h=0, I_ux=I_uy=0)",
            "agrees" if ok else "erratum", f"max |derived - printed| = {e[best]:.2e} (scale {scale_n:.2e})")
    nz = [(i, j) for i in range(4) for j in range(4) if diag_max[i, j] > 1e-10 * scale_n]
    drift_printed = _printed_n_energy_drift(params)
    row("N_i(j,j) (squared terms)", "N_i(j,k) = 0 for j >= k (no nu_j^2 terms)",
        "nonzero: " + ", ".join(f"N{i + 1}({j + 1},{j + 1}) up to {diag_max[i, j]:.3g}" for i, j in nz),
        "erratum" if nz else "agrees",
        "both derivation routes give centrifugal nu_j^2 terms; dropping them (printed N) breaks energy "
        f"conservation: free swing relative energy drift {drift_printed:.2e} vs {1e-12:.0e}-level with them; "
        "and our model with them matches MuJoCo (turning track <= 1e-4 m)")
    # kinematics
    q = rng.uniform(-1.2, 1.2, size=(n_states, 6))
    viol_p = max(np.abs(kin.constraint_matrix(qq, rho) @ paper.g1_printed(qq, rho)).max() for qq in q)
    viol_d = max(np.abs(kin.constraint_matrix(qq, rho) @ kin.input_fields(qq, rho)[0]).max() for qq in q)
    row("eq. 3 g1, 4th entry (v')", "-sin(theta+psi) / (rho cos v)", "-sin(theta+psi) / rho",
        "erratum" if viol_p > 1e-6 and viol_d < 1e-12 else "agrees",
        f"with the printed entry the paper's own constraints are violated: max |A g1| = {viol_p:.3g} m/s per "
        f"m/s of u1 at random q; derived: {viol_d:.1e} (v' = cos psi w_sx - sin psi w_sy from J_s^-1). "
        "Could be OCR repeating the denominator; the formula as read is wrong", source="sec. 2")
    err_js, err_ju = _jacobian_errors(q)
    row("eq. 2 J_s", "J_s printed", "composition rule on eq. 1", "agrees" if err_js < 1e-8 else "erratum",
        f"central differences of (dR_s/dq) R_s^T of eq. 1 against the printed J_s: max {err_js:.1e} at "
        f"{len(q)} random q (difference step 1e-6)", source="sec. 2")
    row("eq. 3 g2", "[0, 0, 0, 0, 1] (5 entries)", "[0, 0, 0, 0, 0, 1]", "ocr-noise",
        "q has 6 entries; theta' = u2 is the only effect of u2", source="sec. 2")
    row("eq. 12 J_u", "[[1,0,s_b],[0,c_a,-s_a c_b],[0,s_a,c_a c_b]]", "composition rule on R_x R_y R_z",
        "agrees" if err_ju < 1e-8 else "erratum",
        f"central differences of (dR_u/dq) R_u^T against the printed J_u: max {err_ju:.1e} at {len(q)} random "
        "angles", source="sec. 3")
    # linearization and inputs
    # the paper's input convention (independent of the MJCF's sign choice): u_f forward
    # (+x_cart, Fbar_31 = -rho) and, for the F-bar row, the print's +rho
    a0, b0 = lin.full_linearization(pp.replace(input_map=((-rho, 0.0), (0.0, 1.0))))
    _, b_plus = lin.full_linearization(pp.replace(input_map=((rho, 0.0), (0.0, 1.0))))
    ap, bp = paper.linear_printed(ms, is_, mu, rho, iz, g)
    err_b_minus = float(np.abs(b0[:, 0] - bp[:, 0]).max())
    err_b_plus = float(np.abs(b_plus[:, 0] - bp[:, 0]).max())
    row("linearized A (12x12)", "sec. 3.2 (garbled; our reading in paper.linear_printed)",
        "route B at x = 0, h = 0, I_uy = 0", "agrees" if np.abs(a0 - ap).max() < 1e-9 else "erratum",
        f"max entry difference {np.abs(a0 - ap).max():.2e}; with our h and I_uy the nu rows change "
        "(h couples nu2 and nu3 through Mbar(0)); the OCR of A shows an extra all-zero row in its upper "
        "block (13 rows): read as layout noise, the 12 x 12 reading above is the one consistent with S(0) nu", source="sec. 3.2")
    row("linearized B", "nu3' = -u_f/(M_u rho), nu4' = u_tau/I_uz",
        "Mbar(0)^-1 Fbar with Fbar_31 = -rho (u_f forward = +x_cart)",
        "agrees" if np.abs(b0 - bp).max() < 1e-9 else "erratum",
        f"max entry difference {np.abs(b0 - bp).max():.2e}", source="sec. 3.2")
    row("F-bar sign of u_f", "Fbar = [0 0 rho 0; 0 0 0 1]^T", "Fbar_31 = -rho for u_f forward",
        "erratum" if err_b_plus > 1e-9 and err_b_minus < 1e-9 else "agrees",
        "with nu3 = w_uy, a cart driving forward (+x_cart, the unicycle direction of sec. 2) has "
        "w_uy < 0; the print's own linear B (-1/(M_u rho)) is Mbar(0)^-1 Fbar only with -rho "
        f"(max |B_derived - B_printed| of the u_f column: {err_b_minus:.2e} with -rho, {err_b_plus:.3g} with the "
        "printed +rho): the print is internally inconsistent", source="sec. 3")
    rank = lin.controllability_rank(params)
    rank0 = lin.controllability_rank(pp)
    row("rank [B AB ... A^11 B]", "6", f"{rank} (our parameters), {rank0} (h=0, I_uy=0)",
        "agrees" if rank == 6 and rank0 == 6 else "erratum",
        "exact rank with rational parameters (sympy); the uncontrollable part at x = 0 is the lateral "
        "roll subsystem (alpha, nu1, y, v), psi, and x - rho u", source="sec. 3.2")
    alpha_rate = a0[2] - a0[6]          # d/dt (x_3 - x_7) = d/dt (u - beta) in the 12-state A
    e11, e12 = -np.eye(12)[10], -np.eye(12)[11]
    xi4_derived = np.abs(alpha_rate - e11).max() < 1e-12
    xi4_printed = np.abs(alpha_rate - e12).max() < 1e-12
    row("xi_4 of eq. 18", "xi_4 = -x_12", "xi_4 = -x_11 (alpha' = u' - beta' = nu2 - (nu2 + nu3) = -nu3)",
        "erratum" if xi4_derived and not xi4_printed else "agrees",
        f"x_12 = nu4 = w_uz is the turn rate; the rows of the 12-state A give d/dt (x_3 - x_7) = -x_11 "
        f"(max |row - (-e_11)| {np.abs(alpha_rate - e11).max():.1e}, against -e_12: {np.abs(alpha_rate - e12).max():.1g}); "
        "possibly an OCR misread of the digit (11 -> 12)", source="sec. 3.2")
    al_, bl_ = lin.longitudinal_numeric(params, mu_theta=0.7, kind="acc")
    alp, blp = paper.longitudinal_printed(ms, is_, mu, rho, params.com_offset, params.cart_inertia[1], g, 0.7)
    row("eq. 18 H and A31, A32", "H = M_s rho^2 + M_u h^2 + I_s + I_uy; -+M_u (rho-h) g / H",
        "same (planar Lagrangian, theta eq. with alpha'' as input)",
        "agrees" if abs(al_[2, 0] - alp[2, 0]) < 1e-12 * abs(alp[2, 0]) else "erratum",
        f"A31 derived {al_[2, 0]:.6g}, printed {alp[2, 0]:.6g} 1/s^2; A32 {al_[2, 1]:.6g} vs {alp[2, 1]:.6g}",
        source="sec. 3.2 eq. 18")
    row("eq. 18 A33 (friction)", "+mu_theta / H", "-mu_theta / H",
        "erratum" if abs(al_[2, 2] - alp[2, 2]) > 1e-9 * abs(alp[2, 2]) else "agrees",
        f"a dissipative torque -mu_theta theta' gives -mu_theta/H (derived {al_[2, 2]:.4g} vs printed "
        f"{alp[2, 2]:.4g} at mu_theta = 0.7); the printed sign makes the friction anti-damping (or the OCR "
        "dropped a minus sign)",
        source="sec. 3.2 eq. 18")
    row("eq. 18 B3", "-(M_u h (rho-h) + I_uy) / H", "(I_uy - M_u h (rho-h)) / H",
        "erratum" if abs(bl_[2, 0] - blp[2, 0]) > 1e-9 * abs(blp[2, 0]) else "agrees",
        f"derived {bl_[2, 0]:.5g}, printed {blp[2, 0]:.5g}; the reaction of the cart's own spin inertia on "
        "the shell opposes the cart's absolute rotation b' = th' - al', so I_uy enters with +; "
        "cross-checked against the 12-state linearization (tests)", source="sec. 3.2 eq. 18")
    det = lin.longitudinal_ctrb_det()
    det_ok = _same_expression(det, lin.longitudinal_ctrb_det_closed_form(), seed)
    obs_generic = lin.longitudinal_observability_rank()
    ctrl_rank, obs_rank = lin.longitudinal_ranks_exact(params, 0.0, "acc")
    ctrl_rank_f, obs_rank_f = lin.longitudinal_ranks_exact(params, 0.0, "force")
    row("eq. 18 controllable / observable", "completely controllable; observable with alpha', alpha, alpha-theta",
        "det ctrb = -M_u g l [M_u g l (I_s + M_s rho^2 + M_u rho h)^2 + mu_theta^2 (I_uy - M_u h l)] / H^4"
        f" (equals sympy's det: {det_ok}); rank ctrb = {ctrl_rank}, rank obsv = {obs_rank} (our parameters, mu_theta = 0); "
        f"force-input variant: {ctrl_rank_f}, {obs_rank_f}; generic rank [C; CA] = {obs_generic}",
        "agrees" if ctrl_rank == 4 and obs_rank == 4 and obs_generic == 4 else "erratum",
        "the determinant is nonzero for every l = rho - h > 0 when mu_theta = 0; with mu_theta > 0 it "
        "vanishes only on the surface M_u g l (I_s + M_s rho^2 + M_u rho h)^2 = mu_theta^2 (M_u h l - I_uy)", source="sec. 3.2 eq. 18")
    wall = time.perf_counter() - t0
    cases = [judge(NAME, "derivation", "paper", "analytic", "printed_Mbar_max_abs_kg_m2", err_m.max(), tol, wall,
                   note="h=0, I_ux=I_uy=0 assumed; tol = 1e-12 * (M_s rho^2 + I_s): round-off"),
             judge(NAME, "derivation", "analytic", "analytic", "ctrb_rank_12state", rank, 6, wall, bound="min",
                   note="paper's claim: 6"),
             judge(NAME, "derivation", "analytic", "analytic", "ctrb_rank_longitudinal", ctrl_rank, 4, wall,
                   bound="min"),
             judge(NAME, "derivation", "analytic", "analytic", "obsv_rank_longitudinal", obs_rank, 4, wall,
                   bound="min")]
    return rows, cases


def _angular_jacobian(rot, angles, eps: float = 1e-6) -> np.ndarray:
    """Columns: world angular velocity per unit rate of each angle, (dR/dq_k) R^T (central differences)."""
    r = rot(*angles)
    cols = []
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        w = (rot(*(angles + d)) - rot(*(angles - d))) / (2 * eps) @ r.T
        cols.append([w[2, 1], w[0, 2], w[1, 0]])
    return np.array(cols).T


def _jacobian_errors(qs) -> tuple[float, float]:
    """Max deviation of the printed J_s (eq. 2, = kin.shell_jacobian) and J_u (eq. 12)
    from the angular velocity of the charts, at the configurations ``qs`` (rows of 6:
    x, y, u, v, psi, theta; the last three also serve as alpha, beta, gamma)."""
    from analytic.sphericle.rotations import shell_rotation
    e_s = e_u = 0.0
    for q in qs:
        u, v, psi = q[2:5]
        e_s = max(e_s, np.abs(_angular_jacobian(shell_rotation, q[2:5]) - kin.shell_jacobian(u, v, psi)).max())
        al, be, _ = q[3:6]
        ju = np.array([[1, 0, np.sin(be)], [0, np.cos(al), -np.sin(al) * np.cos(be)],
                       [0, np.sin(al), np.cos(al) * np.cos(be)]])
        e_u = max(e_u, np.abs(_angular_jacobian(cart_rotation, q[3:6]) - ju).max())
    return float(e_s), float(e_u)


def _same_expression(e1, e2, seed: int) -> bool:
    """Numeric identity check of two sympy expressions at seeded random positive values."""
    rng = np.random.default_rng(seed)
    syms = sorted(e1.free_symbols | e2.free_symbols, key=str)
    for _ in range(5):
        sub = {s: float(rng.uniform(0.1, 2.0)) for s in syms}
        a, b = float(e1.subs(sub)), float(e2.subs(sub))
        if abs(a - b) > 1e-10 * max(abs(a), abs(b), 1e-300):
            return False
    return True


def _printed_n_energy_drift(params: Params) -> float:
    """Relative energy drift of a 3-s free swing of the model with the print's
    N_i(j,j) = 0 (no nu_j^2 terms; ``simulate_zoh(printed_n=True)``) - evidence for the
    N_i(j,j) erratum."""
    s0 = dyn.rest_state()
    s0[6:10] = mat_to_quat(cart_rotation(*FREE_SWING_TILT))
    tr = dyn.simulate_zoh(params, s0, np.zeros((60, 2)), 0.05, printed_n=True)
    e = np.array([dyn.energy(s, params) for s in tr.states])
    return float(np.abs(e - e[0]).max() / _free_swing_energy_scale(params))


# ----------------------------------------------------------------------------
# Report
# ----------------------------------------------------------------------------
def report(out_dir: Path, model_path=None) -> ReportSection:
    """Run everything, write figures into ``out_dir``, return the report section."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path, model, params = _load(model_path)
    store: dict = {}
    cases = run(path, None, _store=store)
    rows, dcases = errata(params)
    cases += dcases
    figs = []

    # floor trajectory
    tu = store["turning"]
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(tu["a"].states[:, 0], tu["a"].states[:, 1], "k-", lw=2.5, label="analytic (dynamic)")
    ax.plot(tu["m"].states[:, 0], tu["m"].states[:, 1], "r--", lw=1.2, label="MuJoCo")
    ax.plot(tu["a_pn"].states[:, 0], tu["a_pn"].states[:, 1], ":", color="gray", lw=1.2,
            label="analytic with the printed N (8 s)")
    kk = store["kinematic"]
    ax.plot(kk["k"]["xy"][:, 0], kk["k"]["xy"][:, 1], "b-", lw=2.5, alpha=0.5, label="kinematic model (slow run)")
    ax.plot(kk["m"].states[:, 0], kk["m"].states[:, 1], "c--", lw=1.2, label="MuJoCo (slow run)")
    ax.set_xlabel("x [m]"); ax.set_ylabel("y [m]"); ax.axis("equal"); ax.legend(fontsize=8)
    ax.set_title("Contact point on the floor")
    figs.append("sphericle_track.png"); fig.tight_layout(); fig.savefig(out_dir / figs[-1], dpi=110); plt.close(fig)

    # quasi-velocities
    fig, axs = plt.subplots(4, 1, figsize=(7, 8), sharex=True)
    labels = ["w_sx", "w_sy", "w_uy", "w_uz"]
    for i, ax in enumerate(axs):
        ax.plot(tu["a"].time, tu["a"].states[:, 10 + i], "k-", lw=2.2, label="analytic")
        ax.plot(tu["m"].time, tu["m"].states[:, 10 + i], "r--", lw=1.0, label="MuJoCo")
        ax.set_ylabel(f"{labels[i]} [rad/s]")
    axs[0].legend(fontsize=8); axs[-1].set_xlabel("t [s]")
    axs[0].set_title("Turning scenario: quasi-velocities nu")
    figs.append("sphericle_nu.png"); fig.tight_layout(); fig.savefig(out_dir / figs[-1], dpi=110); plt.close(fig)

    # differences (log)
    fig, ax = plt.subplots(figsize=(7, 4))
    a, m = tu["a"], tu["m"]
    track = np.hypot(*(a.states[:, :2] - m.states[:, :2]).T)
    es, eu = _orientation_errors(a.states, m.states)
    ax.semilogy(a.time, track + 1e-16, label="track |dx| [m]")
    ax.semilogy(a.time, np.abs(a.states[:, 10:12] - m.states[:, 10:12]).max(1) + 1e-16, label="|d w_s| [rad/s]")
    ax.semilogy(a.time, np.abs(a.states[:, 12:14] - m.states[:, 12:14]).max(1) + 1e-16, label="|d (w_uy, w_uz)| [rad/s]")
    ax.semilogy(a.time, es + 1e-16, label="shell orientation [rad]")
    ax.axhline(1e-4, color="k", ls=":", lw=0.8)
    ax.set_xlabel("t [s]"); ax.legend(fontsize=8); ax.set_title("Turning: analytic - MuJoCo")
    figs.append("sphericle_diff.png"); fig.tight_layout(); fig.savefig(out_dir / figs[-1], dpi=110); plt.close(fig)

    # convergence
    fig, ax = plt.subplots(figsize=(5, 4))
    dts, errs = np.array(tu["dts"]), np.array(tu["errs"])
    o = np.argsort(dts)
    ax.loglog(dts[o], errs[o], "o-", label=f"track error, 8 s (slope {tu['order']:.2f})")
    ax.loglog(dts[o], errs[o][-1] * dts[o] / dts[o][-1], "k:", label="first order")
    ax.axhline(1e-4, color="r", ls="--", lw=0.8, label="aim 1e-4 m")
    ax.set_xlabel("MuJoCo timestep [s]"); ax.set_ylabel("max track difference [m]"); ax.legend(fontsize=8)
    figs.append("sphericle_convergence.png"); fig.tight_layout(); fig.savefig(out_dir / figs[-1], dpi=110); plt.close(fig)

    # straight + linear
    st = store["straight"]
    fig, axs = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    tt = st["ms"].time
    axs[0].plot(tt, st["xi_mj"][:, 0] * params.shell_radius, "r-", label="MuJoCo (0.1 N pulse)")
    axs[0].plot(tt, st["xi_lin"][:, 0] * params.shell_radius, "k--", label="linear longitudinal")
    axs[0].set_ylabel("x [m]"); axs[0].legend(fontsize=8)
    axs[1].plot(tt, st["xi_mj"][:, 0] - st["xi_mj"][:, 1], "r-")
    axs[1].plot(tt, st["xi_lin"][:, 0] - st["xi_lin"][:, 1], "k--")
    axs[1].set_ylabel("cart pitch beta [rad]"); axs[1].set_xlabel("t [s]")
    figs.append("sphericle_longitudinal.png"); fig.tight_layout(); fig.savefig(out_dir / figs[-1], dpi=110); plt.close(fig)

    md = _markdown(cases, rows, figs, params, path)
    return ReportSection(NAME, "The Sphericle (Bicchi et al.)", md, figs, cases, rows,
                         time.perf_counter() - t_start)


def _cell(text: str) -> str:
    """Escape a string for a markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _markdown(cases, rows, figs, params, path) -> str:
    by = {(c.scenario, c.reference, c.candidate, c.metric): c for c in cases}
    track = by.get(("turning", "analytic:dynamic", "mujoco", "track_8s_max_abs_m"))
    order = by.get(("turning", "analytic:dynamic", "mujoco(dt sweep)", "convergence_order"))
    lines = [f"Model: `{Path(path).name}` (our parameters: rho={params.shell_radius:g} m, "
             f"M_s={params.shell_mass:g} kg, M_u={params.cart_mass:g} kg, h={params.com_offset:g} m, "
             f"I_u={params.cart_inertia} kg m^2).", "",
             "Analytic side: our own derivation (two symbolic routes, Kane in rotation-matrix form and "
             "Lagrange in the paper's coordinates with S^T projection, agreeing to round-off), with the "
             "COM offset h and a full diagonal cart inertia; orientations integrated as quaternions, so "
             "the (u, v, psi) chart singularity is no obstacle. MuJoCo side: frictional condim-4 contact "
             "with noslip for rolling without slip or spin; the cart on a ball joint at the shell centre, "
             f"its no-side-slip constraint a per-axis damper (kv = {params.side_slip_damping:g} N m s/rad) "
             "on the ball joint's x axis under implicitfast. Inputs: zero-order hold, 0.01 s periods.", ""]
    if track is not None and order is not None:
        lines += [f"Turning scenario: the floor tracks agree to {track.value:.2g} m over 8 s "
                  f"({'meets' if track.passed else 'MISSES'} the 1e-4 m aim); the difference is first order "
                  f"in the MuJoCo timestep (slope {order.value:.2f}), i.e. integrator error, not modelling.", ""]
    rich = [c for c in cases if c.candidate == RICHARDSON]
    chart = by.get(("turning", "analytic:dynamic", "analytic:dynamic", "chart_v_max_abs_rad"))
    if rich:
        worst = max(rich, key=lambda c: c.value / c.tolerance)
        lines += [f"Sharp check: the analytic model against the dt -> 0 (Richardson) extrapolation 2 MuJoCo(dt) - "
                  f"MuJoCo(2 dt), tolerance 0.1 x step-doubling estimate + 1.5 x contact floor: "
                  f"{sum(c.passed for c in rich)}/{len(rich)} records pass, the closest "
                  f"{worst.scenario}/{worst.metric} at {worst.value / worst.tolerance:.2f} of its tolerance. The "
                  "step-doubling records (candidate mujoco) only check MuJoCo's first-order self-consistency: a "
                  "model error of up to ~0.5 c dt hides in them.", ""]
    if chart is not None:
        lines += [f"The turning run's contact point passes the (u, v, psi) chart pole: max |v| = {chart.value:.6f} rad "
                  "(pi/2 = 1.570796).", ""]
    lines += [
             "| scenario | reference | candidate | metric | value | tolerance | pass | note |",
             "|---|---|---|---|---|---|---|---|"]
    for c in cases:
        tol = "-" if c.tolerance is None else (f"{'>=' if c.bound == 'min' else '<='} {c.tolerance:.3g}")
        lines.append(f"| {c.scenario} | {c.reference} | {c.candidate} | {c.metric} | {c.value:.4g} | {tol} | "
                     f"{'yes' if c.passed else '**NO**'} | {_cell(c.note)} |")
    lines += ["", "Errata (printed formula vs our derivation):", "",
              "| source | item | printed | derived | verdict | evidence |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.source} | {_cell(r.item)} | {_cell(r.printed)} | {_cell(r.derived)} | {r.verdict} | "
                     f"{_cell(r.evidence)} |")
    lines += [""] + [f"![{f}]({f})" for f in figs]
    return "\n".join(lines)
