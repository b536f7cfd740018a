"""Running the MuJoCo twin (``models_xml/butterfly.xml``) under the zero-order-hold protocol.

The harness-side observables are extracted from MuJoCo's own state, with the
exact geometry of :mod:`.geometry` used only to *measure* (footpoint of the ball
centre on the outline, normal direction for projecting the contact force):

* ``theta``, ``theta_dot``   frame hinge, rad, rad/s
* ``ball_xz``                ball centre (world x, z), m; ``ball_y`` out-of-plane drift, m
* ``beta``                   footpoint of the ball centre on the outline (frame), rad
* ``offset``                 normal distance of the ball centre from the outline, m
                             (rho on the exact path; less by ~1.5x the penetration)
* ``spin``                   ball angular velocity about +y (world), rad/s
* ``beta_dot``               from the relative velocity along the tangent, rad/s
* ``normal_force``, ``tangential_force``  sum of all ball contacts' force vectors
                             (world), projected on n_w and t_w, N
* ``n_contacts``             number of active ball contacts
* ``mean_normal_force``, ``mean_tangential_force``  the same, averaged over all MuJoCo steps of
                             the control period ending at the sample (impulse / period, from the
                             ball's momentum change), N
* ``energy``                 kinetic + potential energy (frame + ball, isotropic ball inertia), J
* ``slip``                   slip velocity of the ball at the contact along t, m/s
"""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from crossval.errors import SimulationError
from crossval.mjcf import check_data, load_model

from .integrate import Trajectory
from .params import Params


class Twin:
    """A loaded MJCF with its parameters and the ids the runner needs."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.model = load_model(self.path)
        self.params = Params.from_model(self.model, self.path)
        m = self.model                      # names checked by Params.from_model (crossval.mjcf.require)
        frame = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "frame")
        self.ball = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
        self.actuator = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "frame_motor")
        self.hinge = [j for j in range(m.njnt) if m.jnt_bodyid[j] == frame][0]
        self.free = [j for j in range(m.njnt) if m.jnt_bodyid[j] == self.ball][0]
        self.ball_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == self.ball}
        if m.actuator_trntype[self.actuator] != mujoco.mjtTrn.mjTRN_JOINT or \
                m.actuator_trnid[self.actuator, 0] != self.hinge:
            raise SimulationError(self.path, "actuator 'frame_motor' must drive the frame hinge")
        self.gear = float(m.actuator_gear[self.actuator, 0])
        self._f6 = np.zeros(6)

    def initial_data(self, theta=0.0, beta=0.0, theta_dot=0.0, beta_dot=0.0):
        """MjData with the ball on the exact centre path, rolling, at the given reduced state."""
        m, p = self.model, self.params
        d = mujoco.MjData(m)
        o = p.outline
        qa, va = m.jnt_qposadr[self.hinge], m.jnt_dofadr[self.hinge]
        qb, vb = m.jnt_qposadr[self.free], m.jnt_dofadr[self.free]
        c, s = np.cos(theta), np.sin(theta)
        R = np.array([[c, s], [-s, c]])
        pf = o.centre_path(beta)
        P = R @ pf
        t_w = R @ o.unit_tangent(beta)
        v_rel = o.centre_path_speed(beta) * beta_dot * t_w
        v = v_rel + theta_dot * np.array([P[1], -P[0]])
        spin = theta_dot + o.centre_path_speed(beta) * beta_dot / p.rho
        phi = theta + o.centre_path_arc_length(beta) / p.rho
        d.qpos[qa] = theta
        d.qvel[va] = theta_dot
        d.qpos[qb:qb + 3] = (P[0], 0.0, P[1])
        d.qpos[qb + 3:qb + 7] = (np.cos(phi / 2), 0.0, np.sin(phi / 2), 0.0)
        d.qvel[vb:vb + 3] = (v[0], 0.0, v[1])
        d.qvel[vb + 3:vb + 6] = (0.0, spin, 0.0)      # local frame; rotation about y keeps y
        mujoco.mj_forward(m, d)
        return d

    def _ball_force(self, d):
        """Sum of the contact forces on the ball (world frame), N."""
        F = np.zeros(3)
        f = self._f6
        for i in range(d.ncon):
            con = d.contact[i]
            g1, g2 = con.geom1, con.geom2
            if g1 in self.ball_geoms or g2 in self.ball_geoms:
                mujoco.mj_contactForce(self.model, d, i, f)
                fw = con.frame.reshape(3, 3).T @ f[:3]
                F += -fw if g1 in self.ball_geoms else fw
        return F

    def observe(self, d, beta_guess=None):
        m, p = self.model, self.params
        o = p.outline
        qa, va = m.jnt_qposadr[self.hinge], m.jnt_dofadr[self.hinge]
        qb, vb = m.jnt_qposadr[self.free], m.jnt_dofadr[self.free]
        th, thd = d.qpos[qa], d.qvel[va]
        X = d.qpos[qb:qb + 3].copy()
        V = d.qvel[vb:vb + 3].copy()
        rot = d.xmat[self.ball].reshape(3, 3)
        w = rot @ d.qvel[vb + 3:vb + 6]
        c, s = np.cos(th), np.sin(th)
        R = np.array([[c, s], [-s, c]])
        pf = R.T @ X[[0, 2]]
        beta, off = o.footpoint(pf, beta0=beta_guess)
        n_w = R @ o.outward_normal(beta)
        t_w = R @ o.unit_tangent(beta)
        v_rel = V[[0, 2]] - thd * np.array([X[2], -X[0]])
        beta_dot = (v_rel @ t_w) / o.centre_path_speed(beta)
        F = self._ball_force(d)
        nc = sum(1 for i in range(d.ncon) if d.contact[i].geom1 in self.ball_geoms
                 or d.contact[i].geom2 in self.ball_geoms)
        Fxz = F[[0, 2]]
        energy = 0.5 * (p.frame_inertia * thd * thd + p.ball_mass * (V @ V) + p.ball_inertia * (w @ w)) \
            + p.ball_mass * p.gravity * X[2]
        return dict(theta=th, theta_dot=thd, ball_xz=X[[0, 2]], ball_y=X[1], beta=float(beta),
                    ball_velocity_xz=V[[0, 2]], force_xz=Fxz,
                    offset=float(off), spin=w[1], beta_dot=beta_dot, normal_force=Fxz @ n_w,
                    tangential_force=Fxz @ t_w, n_contacts=nc, energy=energy,
                    slip=float(v_rel @ t_w - p.rho * (w[1] - thd)))

    def run(self, t_end, period, signal=None, feedback=None, x0=(0.0, 0.0, 0.0, 0.0)):
        """Run the twin; ctrl set once per control period (integer number of steps)."""
        m = self.model
        n_sub = int(round(period / m.opt.timestep))
        if n_sub < 1 or abs(n_sub * m.opt.timestep - period) > 1e-12:
            raise SimulationError(self.path, f"control period {period} s is not a multiple of the "
                                             f"timestep {m.opt.timestep} s")
        d = self.initial_data(*x0)
        n_per = int(round(t_end / period))
        obs = [self.observe(d, beta_guess=x0[1])]
        us = []
        for k in range(n_per):
            t0 = k * period
            if feedback is not None:
                o = obs[-1]
                u = float(feedback(t0, np.array([o["theta"], o["beta"], o["theta_dot"], o["beta_dot"]])))
            elif signal is not None:
                u = float(signal(t0 + 0.5 * period))
            else:
                u = 0.0
            us.append(u)
            d.ctrl[self.actuator] = u / self.gear
            mujoco.mj_step(m, d, nstep=n_sub)
            check_data(m, d, self.path)
            obs.append(self.observe(d, beta_guess=obs[-1]["beta"]))
            if k == 0 and obs[0]["n_contacts"] == 0 and obs[1]["n_contacts"] == 0:
                raise SimulationError(self.path, "the ball touches no plate at t = 0 nor during the first "
                                                 "control period (check the ball's and the edge capsules' "
                                                 "contype/conaffinity and <exclude> pairs)")
        us.append(us[-1] if us else 0.0)
        keys = obs[0].keys()
        out = {k: np.array([o[k] for o in obs]) for k in keys}
        o = self.params.outline
        th = out["theta"]
        c, s = np.cos(th), np.sin(th)
        n_f, t_f = o.outward_normal(out["beta"]), o.unit_tangent(out["beta"])
        n_w = np.column_stack([c * n_f[:, 0] + s * n_f[:, 1], -s * n_f[:, 0] + c * n_f[:, 1]])
        t_w = np.column_stack([c * t_f[:, 0] + s * t_f[:, 1], -s * t_f[:, 0] + c * t_f[:, 1]])
        # Period mean of the contact force on the ball = impulse / period. Only gravity and the
        # contacts act on the ball and MuJoCo's velocity update is v+ = v + dt (F/m - g), so the
        # mean over the period's steps is exactly m dv/period + m g e_z.
        p = self.params
        vel = out["ball_velocity_xz"]
        mean = np.empty_like(vel)
        mean[0] = out["force_xz"][0]
        mean[1:] = p.ball_mass * np.diff(vel, axis=0) / period
        mean[1:, 1] += p.ball_mass * p.gravity
        out["mean_force_xz"] = mean
        out["mean_normal_force"] = np.sum(out["mean_force_xz"] * n_w, axis=1)
        out["mean_tangential_force"] = np.sum(out["mean_force_xz"] * t_w, axis=1)
        time = period * np.arange(len(obs))
        states = np.column_stack([out["theta"], out["beta"], out["theta_dot"], out["beta_dot"]])
        return Trajectory(time, states, np.array(us), out, dict(model=str(self.path),
                                                              timestep=m.opt.timestep))
