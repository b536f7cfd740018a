"""Running the shell-pendulum MJCF files under a held input law.

Observables are read from the simulated state with the same names and signs
as the analytic side (:mod:`analytic.shell_pendulum.formulations`):
ball position x [m], ball angle theta_b and pendulum angle theta_p
(absolute, counter-clockwise seen from the front, i.e. about world -y) [rad],
their rates [rad/s].  For the contact model the ball angle is extracted from
the free joint's quaternion (rotation about -y) and unwrapped.
"""
from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from analytic.shell_pendulum.params import ShellPendulumParams
from crossval.core.errors import SimulationError
from crossval.core.mjcf import check_data
from crossval.core.signals import InputLaw, held_samples, steps_per_period
from crossval.core.trajectory import Trajectory

from .model import ShellPendulumLayout, read_params


def _angle_about(quat: np.ndarray, axis: np.ndarray) -> float:
    """Rotation angle of ``quat`` about ``axis`` (assumes the rotation is about that axis)."""
    return 2.0 * np.arctan2(quat[1:] @ axis, quat[0])


UNITS = {"ball_position": "m", "ball_angle": "rad", "pendulum_angle": "rad", "motor_angle": "rad",
         "ball_rate": "rad/s", "pendulum_rate": "rad/s", "coupling_violation": "m",
         "penetration": "m", "lateral": "m", "motor_torque": "N m"}


class ShellPendulumSim:
    """A compiled shell-pendulum model, its parameters, and a stepping loop.

    Parameters
    ----------
    model : mujoco.MjModel
        Compiled from ``path`` with plain ``MjModel.from_xml_path``.
    path : Path
        The MJCF file, for error messages.
    """

    def __init__(self, model: mujoco.MjModel, path: str | Path):
        self.model = model
        self.path = Path(path)
        self.params: ShellPendulumParams
        self.layout: ShellPendulumLayout
        self.params, self.layout = read_params(model, path)
        lay = self.layout
        self._axis_world = np.asarray(lay.rolling_axis)
        # rolling axis in the shell frame (the pendulum hinge axis)
        self._axis_local = np.asarray(model.jnt_axis[model.body_jntadr[lay.pendulum]], float)
        # where write_state writes (pendulum first, then the shell's coordinates)
        if lay.kind == "planar":
            self._qpos_index = [lay.pendulum_qpos, lay.shell_angle_qpos, lay.shell_x_qpos]
            self._qvel_index = [lay.pendulum_dof, lay.shell_angle_dof, lay.shell_x_dof]
        else:
            q0, d0 = lay.shell_x_qpos, lay.shell_x_dof
            self._qpos_index = [lay.pendulum_qpos, *range(q0, q0 + 3),
                                *range(lay.shell_angle_qpos, lay.shell_angle_qpos + 4)]
            self._qvel_index = [lay.pendulum_dof, *range(d0, d0 + 6)]
        self._x0 = float(model.qpos0[lay.shell_x_qpos])
        if lay.kind == "contact":
            self._y0, self._z0 = (float(v) for v in model.qpos0[lay.shell_x_qpos + 1:lay.shell_x_qpos + 3])
        self.settle_report: dict | None = None

    # -- state <-> observables ------------------------------------------------------
    #: contact model: seconds of zero-input settling before t = 0 (see :meth:`_settle`)
    SETTLE_S = 0.1

    def set_state(self, data: mujoco.MjData, theta0=(0.0, 0.0), dtheta0=(0.0, 0.0),
                  settle: float | None = None) -> None:
        """Put the robot at absolute angles theta0 = (theta_b, theta_p), rates dtheta0, rolling.

        The contact model is settled on the floor first when it starts at rest in the
        zero position
        (``settle`` seconds, default :attr:`SETTLE_S`; 0 disables).
        """
        if settle is None:
            settle = self.SETTLE_S if not any(theta0) and not any(dtheta0) else 0.0
        mujoco.mj_resetData(self.model, data)
        self.write_state(data, theta0, dtheta0)
        if self.layout.kind == "contact" and settle > 0.0:
            self._settle(data, settle)
        mujoco.mj_forward(self.model, data)

    def write_state(self, data: mujoco.MjData, theta, dtheta) -> None:
        """Write ``qpos`` and ``qvel`` of the rolling state at absolute angles ``theta =
        (theta_b, theta_p)`` [rad] and rates ``dtheta`` [rad/s] (the rest of ``data`` as it is):
        the state map of the analytic models into this twin."""
        tb, tp = theta
        wb, wp = dtheta
        q, v = data.qpos, data.qvel
        R = self.params.shell_radius
        qi, vi = self._qpos_index, self._qvel_index
        q[qi[0]], v[vi[0]] = tp - tb, wp - wb
        if self.layout.kind == "planar":
            q[qi[1]], q[qi[2]] = tb, self._x0 - R * tb
            v[vi[1]], v[vi[2]] = wb, -R * wb
        else:
            c, s = np.cos(tb / 2), np.sin(tb / 2)
            ax, ay, az = self._axis_world
            q[qi[1]], q[qi[2]], q[qi[3]] = self._x0 - R * tb, self._y0, self._z0
            q[qi[4]], q[qi[5]], q[qi[6]], q[qi[7]] = c, s * ax, s * ay, s * az
            bx, by, bz = self._axis_local
            v[vi[1]], v[vi[2]], v[vi[3]] = -R * wb, 0.0, 0.0
            v[vi[4]], v[vi[5]], v[vi[6]] = wb * bx, wb * by, wb * bz

    def write_states(self, theta: np.ndarray, dtheta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`write_state` at many states: ``theta``, ``dtheta`` (N, 2) [rad, rad/s] give
        ``qpos`` (N, nq) and ``qvel`` (N, nv), the entries it does not write at their values
        after ``mj_resetData`` (the same arithmetic, element by element)."""
        N = len(theta)
        q = np.tile(self.model.qpos0, (N, 1))
        v = np.zeros((N, self.model.nv))
        tb, tp = theta[:, 0], theta[:, 1]
        wb, wp = dtheta[:, 0], dtheta[:, 1]
        R = self.params.shell_radius
        qi, vi = self._qpos_index, self._qvel_index
        q[:, qi[0]], v[:, vi[0]] = tp - tb, wp - wb
        if self.layout.kind == "planar":
            q[:, qi[1]], q[:, qi[2]] = tb, self._x0 - R * tb
            v[:, vi[1]], v[:, vi[2]] = wb, -R * wb
        else:
            c, s = np.cos(tb / 2), np.sin(tb / 2)
            ax, ay, az = self._axis_world
            q[:, qi[1]], q[:, qi[2]], q[:, qi[3]] = self._x0 - R * tb, self._y0, self._z0
            q[:, qi[4]], q[:, qi[5]], q[:, qi[6]], q[:, qi[7]] = c, s * ax, s * ay, s * az
            bx, by, bz = self._axis_local
            v[:, vi[1]], v[:, vi[2]], v[:, vi[3]] = -R * wb, 0.0, 0.0
            v[:, vi[4]], v[:, vi[5]], v[:, vi[6]] = wb * bx, wb * by, wb * bz
        return q, v

    def _settle(self, data: mujoco.MjData, duration: float) -> None:
        """Let the contact model come to rest on the floor at zero input, then reset the clock.

        The MJCF places the shell touching the floor with zero penetration, which
        is not the equilibrium of a soft contact: without settling, the first
        steps are a small drop (~1e-8 m) that coincides with the first torque.
        Only the shell's height and the contact state change; the settled drift
        of x is recorded in ``self.settle_report``.
        """
        m, lay = self.model, self.layout
        x_before = float(data.qpos[lay.shell_x_qpos])
        mujoco.mj_step(m, data, nstep=max(1, int(round(duration / m.opt.timestep))))
        check_data(m, data, self.path)
        self.settle_report = {"duration_s": duration,
                              "x_drift_m": float(data.qpos[lay.shell_x_qpos]) - x_before,
                              "penetration_m": self.params.shell_radius - float(data.qpos[lay.shell_x_qpos + 2]),
                              "max_speed": float(np.abs(data.qvel).max())}
        data.time = 0.0

    def observe(self, data: mujoco.MjData) -> dict[str, float]:
        lay = self.layout
        alpha, dalpha = data.qpos[lay.pendulum_qpos], data.qvel[lay.pendulum_dof]
        if lay.kind == "planar":
            tb, wb = data.qpos[lay.shell_angle_qpos], data.qvel[lay.shell_angle_dof]
        else:
            q0, d0 = lay.shell_angle_qpos, lay.shell_x_dof
            tb = _angle_about(data.qpos[q0:q0 + 4], self._axis_world)
            wb = data.qvel[d0 + 3:d0 + 6] @ self._axis_local
        # displacement from the model's initial position, as on the analytic side (x0 = 0)
        x = data.qpos[lay.shell_x_qpos] - self.model.qpos0[lay.shell_x_qpos]
        return {"ball_position": float(x), "ball_angle": float(tb),
                "pendulum_angle": float(tb + alpha), "motor_angle": float(alpha),
                "ball_rate": float(wb), "pendulum_rate": float(wb + dalpha)}

    # -- simulation -----------------------------------------------------------------
    def simulate(self, law: InputLaw, t_final: float, *, excess: bool = False,
                 label: str | None = None, theta0=(0.0, 0.0), dtheta0=(0.0, 0.0),
                 settle: float | None = None) -> Trajectory:
        """Step the model under ``law``; ``excess`` adds the reaction -tau on the shell again.

        The excess torque is applied as ``xfrc_applied`` on the shell (a Cartesian
        torque -tau about the rolling axis), not written into the MJCF: the
        file models the real mechanism.
        """
        m, lay, R = self.model, self.layout, self.params.shell_radius
        data = mujoco.MjData(m)
        self.set_state(data, theta0, dtheta0, settle)
        nsub = steps_per_period(law.period, m.opt.timestep, self.path)
        n = int(round(t_final / law.period))
        names = ("ball_position", "ball_angle", "pendulum_angle", "motor_angle", "ball_rate",
                 "pendulum_rate")
        out = np.empty((n + 1, len(names)))
        extra = {"coupling_violation": np.empty(n + 1), "penetration": np.empty(n + 1),
                 "lateral": np.empty(n + 1), "qpos": np.empty((n + 1, m.nq))}
        torque = np.empty(n)

        def record(i):
            o = self.observe(data)
            out[i] = [o[k] for k in names]
            extra["qpos"][i] = data.qpos
            extra["coupling_violation"][i] = o["ball_position"] + R * o["ball_angle"]
            if lay.kind == "contact":
                extra["penetration"][i] = R - data.qpos[lay.shell_x_qpos + 2]
                extra["lateral"][i] = data.qpos[lay.shell_x_qpos + 1] - m.qpos0[lay.shell_x_qpos + 1]
            else:
                extra["penetration"][i] = 0.0
                extra["lateral"][i] = 0.0
            return o

        law.reset()
        if not law.feedback:
            return self._rollout(data, law, n, nsub, excess, label)
        obs = record(0)
        unwrap_prev = obs["ball_angle"]
        start = time.perf_counter()
        for k in range(n):
            tau = float(law(k, k * law.period, obs)[0])
            torque[k] = tau
            data.ctrl[lay.motor] = tau / lay.motor_gain
            if excess:
                data.xfrc_applied[lay.shell, 3:6] = -tau * self._axis_world
            mujoco.mj_step(m, data, nstep=nsub)
            if k % 64 == 63 or not np.isfinite(data.qvel[lay.pendulum_dof]):
                check_data(m, data, self.path)
            obs = record(k + 1)
            if lay.kind == "contact":   # unwrap the quaternion angle against the previous sample
                tb = obs["ball_angle"]
                tb += 2 * np.pi * np.round((unwrap_prev - tb) / (2 * np.pi))
                unwrap_prev = tb
                out[k + 1, 1] = tb
                out[k + 1, 2] = tb + obs["motor_angle"]
                obs["ball_angle"], obs["pendulum_angle"] = tb, tb + obs["motor_angle"]
                extra["coupling_violation"][k + 1] = obs["ball_position"] + R * tb
        check_data(m, data, self.path)
        wall = time.perf_counter() - start
        outputs = {k: out[:, i] for i, k in enumerate(names)}
        meta = {"wall_s": wall, "timestep": m.opt.timestep, "steps": n * nsub,
                "integrator": mujoco.mjtIntegrator(m.opt.integrator).name, "kind": lay.kind,
                "excess": excess, "settle": self.settle_report}
        return Trajectory(label or f"mujoco_{lay.kind}", np.arange(n + 1) * law.period, outputs,
                          {"motor_torque": torque}, extra, meta, UNITS)

    def _rollout(self, data: mujoco.MjData, law: InputLaw, n: int, nsub: int, excess: bool,
                 label: str | None) -> Trajectory:
        """An open-loop law: every step in one :func:`mujoco.rollout` call (no Python per period).

        The held ctrl (and the excess torque, as ``xfrc_applied``) is given per step; the
        states at the period boundaries are the same as those of stepping period by period.
        """
        from mujoco import rollout

        m, lay, R = self.model, self.layout, self.params.shell_radius
        torque = held_samples(law, n)[:, 0]
        spec = mujoco.mjtState.mjSTATE_CTRL | (mujoco.mjtState.mjSTATE_XFRC_APPLIED if excess else 0)
        control = np.zeros((n, m.nu + (6 * m.nbody if excess else 0)))
        control[:, lay.motor] = torque / lay.motor_gain
        if excess:
            cols = m.nu + 6 * lay.shell + np.arange(3, 6)
            control[:, cols] = -torque[:, None] * self._axis_world
        full = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.empty(mujoco.mj_stateSize(m, full))
        mujoco.mj_getState(m, data, state0, full)
        start = time.perf_counter()
        states, _ = rollout.rollout(m, data, state0, np.repeat(control, nsub, axis=0),
                                    control_spec=int(spec), initial_warmstart=data.qacc_warmstart)
        wall = time.perf_counter() - start
        check_data(m, data, self.path)
        t0 = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
        boundary = np.vstack([state0, states[0, nsub - 1::nsub]])
        if not np.all(np.isfinite(boundary)):
            raise SimulationError(self.path, "state became non-finite (NaN/inf) during the run")
        qpos, qvel = boundary[:, t0:t0 + m.nq], boundary[:, t0 + m.nq:t0 + m.nq + m.nv]
        outputs, extra = self._observe_series(qpos, qvel)
        meta = {"wall_s": wall, "timestep": m.opt.timestep, "steps": n * nsub,
                "integrator": mujoco.mjtIntegrator(m.opt.integrator).name, "kind": lay.kind,
                "excess": excess, "settle": self.settle_report, "rollout": True}
        return Trajectory(label or f"mujoco_{lay.kind}", np.arange(n + 1) * law.period, outputs,
                          {"motor_torque": torque}, extra, meta, UNITS)

    def _observe_series(self, qpos: np.ndarray, qvel: np.ndarray):
        """:meth:`observe` over a series of states (the contact angle unwrapped as it goes)."""
        m, lay, R = self.model, self.layout, self.params.shell_radius
        alpha, dalpha = qpos[:, lay.pendulum_qpos], qvel[:, lay.pendulum_dof]
        x = qpos[:, lay.shell_x_qpos] - m.qpos0[lay.shell_x_qpos]
        if lay.kind == "planar":
            tb, wb = qpos[:, lay.shell_angle_qpos].copy(), qvel[:, lay.shell_angle_dof]
            pen = lat = np.zeros(len(x))
        else:
            q0, d0 = lay.shell_angle_qpos, lay.shell_x_dof
            raw = [_angle_about(q, self._axis_world) for q in qpos[:, q0:q0 + 4]]
            tb = np.empty(len(raw))
            prev = tb[0] = raw[0]
            for i in range(1, len(raw)):      # unwrap against the previous sample, as observed
                v = raw[i] + 2 * np.pi * np.round((prev - raw[i]) / (2 * np.pi))
                tb[i] = prev = v
            wb = qvel[:, d0 + 3:d0 + 6] @ self._axis_local
            pen = R - qpos[:, lay.shell_x_qpos + 2]
            lat = qpos[:, lay.shell_x_qpos + 1] - m.qpos0[lay.shell_x_qpos + 1]
        outputs = {"ball_position": x, "ball_angle": tb, "pendulum_angle": tb + alpha,
                   "motor_angle": alpha.copy(), "ball_rate": wb.copy(),
                   "pendulum_rate": wb + dalpha}
        extra = {"coupling_violation": x + R * tb, "penetration": pen, "lateral": lat,
                 "qpos": qpos.copy()}
        return outputs, extra

    def qpos_at(self, theta, dtheta) -> np.ndarray:
        """The model's qpos at absolute angles ``(theta_b, theta_p)`` rolling (no settling)."""
        data = mujoco.MjData(self.model)
        self.set_state(data, tuple(theta), tuple(dtheta), settle=0.0)
        return data.qpos.copy()

    def energy(self, data: mujoco.MjData) -> float:
        """Mechanical energy T + V [J] of the current state (potential zero at z = 0)."""
        m = self.model
        Mv = np.empty(m.nv)
        mujoco.mj_mulM(m, data, Mv, data.qvel)
        T = 0.5 * float(data.qvel @ Mv)
        V = -float(np.sum(m.body_mass * (data.xipos @ m.opt.gravity)))
        return T + V
