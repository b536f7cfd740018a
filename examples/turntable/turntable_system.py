"""The turntable robot wired to the harness through the public API (what a user writes).

``crossval --systems examples/turntable/turntable_system.py run turntable`` runs it;
``test_turntable.py`` checks it with pytest.  Parameters come from turntable.xml.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import mujoco
import numpy as np

from crossval.api import (ConvergenceSpec, MechanicsModel, ModelSystem, OpenLoop, Premise,
                          Scenario, Step, Tolerance, judge, register)

import turntable_many      # optional: the maps at many states at once (a speed-up of the check)

HERE = Path(__file__).resolve().parent


def _derive() -> MechanicsModel:
    """The Kane model of turntable_model.py as numeric code (runs on a cache miss only)."""
    from turntable_model import derive
    d = derive()
    return MechanicsModel.from_kane(d.kane, d.q, d.u, d.params, d.inputs, outputs=d.outputs,
                                    input_rates="held")


# derived once, then read from the disk cache as generated code: a warm start does not import
# sympy; any edit of turntable_model.py derives again
MODEL = MechanicsModel.cached(_derive, sources=[HERE / "turntable_model.py"], name="turntable")
OMEGA = 1.5            # rad/s, the table rate held over the run


def _penetration(model) -> float:
    """Static penetration (m) of the ball resting on the still table: the MuJoCo start height
    (simulated once per compiled contact setting, then remembered)."""
    key = (model.opt.timestep, model.geom_solref.tobytes(), model.geom_solimp.tobytes(),
           model.geom_size.tobytes(), model.body_mass.tobytes(), model.opt.gravity.tobytes())
    if key not in _PENETRATION:
        _PENETRATION[key] = _settled_penetration(model)
    return _PENETRATION[key]


_PENETRATION: dict = {}


def _settled_penetration(model) -> float:
    data = mujoco.MjData(model)
    data.qpos[model.joint("ball_free").qposadr[0] + 2] = model.geom("ball_geom").size[0]
    mujoco.mj_step(model, data, nstep=int(round(0.5 / model.opt.timestep)))
    return float(-data.contact[0].dist) if data.ncon else 0.0


def to_mujoco(model, data, t, x, u, p):
    """Put MuJoCo at the analytic state x: table at rate Omega (angle Omega t), ball rolling."""
    qa, va = model.jnt_qposadr[model.joint("ball_free").id], model.jnt_dofadr[model.joint("ball_free").id]
    hinge = model.joint("table_hinge").id
    w = np.empty(3)
    w[:2], w[2] = MODEL.dependent_speeds(x, u, p), x[8]           # omega_x, omega_y, omega_z
    quat = x[2:6] / np.linalg.norm(x[2:6])
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, quat)
    data.qpos[model.jnt_qposadr[hinge]] = u[0] * t
    data.qvel[model.jnt_dofadr[hinge]] = data.ctrl[model.actuator("table_motor").id] = u[0]
    data.qpos[qa:qa + 3] = x[0], x[1], p[1] - _penetration(model)
    data.qpos[qa + 3:qa + 7] = quat
    data.qvel[va:va + 3] = x[6], x[7], 0.0
    data.qvel[va + 3:va + 6] = rot.reshape(3, 3).T @ w                # angular: body frame


def _ball_frame(model, x):
    """The ball's free-joint dof address and its rotation matrix R (body to world)."""
    va = model.jnt_dofadr[model.joint("ball_free").id]
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, x[2:6] / np.linalg.norm(x[2:6]))
    return va, rot.reshape(3, 3)


def map_jacobian(model, t, x, u, p):
    """d qvel / d(v_x, v_y, omega_z) of to_mujoco: the rolling constraint's omega_x = (Omega x -
    v_y)/r, omega_y = (v_x + Omega y)/r (turntable_model.py), turned into the body frame."""
    va, rot = _ball_frame(model, x)
    J = np.zeros((model.nv, 3))
    J[va:va + 2, :2] = np.eye(2)
    J[va + 3:va + 6] = rot.T @ np.array([[0.0, -1.0 / p[1], 0.0], [1.0 / p[1], 0.0, 0.0],
                                         [0.0, 0.0, 1.0]])
    return J


def map_drift(model, t, x, u, p, xdot, udot):
    """d qvel/dt of to_mujoco along the rates xdot, speeds held, the table's rate moving at
    udot[0]: the hinge's rate udot[0]; the body-frame spin R^T w changes as R^T (dw/dt + w x
    w_R), w_R the attitude's rate 2 vec(dq/dt conj(q)) (of the normalised quaternion)."""
    va, rot = _ball_frame(model, x)
    q = x[2:6] / np.linalg.norm(x[2:6])
    dq = xdot[2:6] / np.linalg.norm(x[2:6])
    dq = dq - q * (q @ dq)
    w_rot = 2.0 * (q[0] * dq[1:] - dq[0] * q[1:] + np.cross(q[1:], dq[1:]))
    r, omega, rate = p[1], u[0], udot[0]
    w = np.array([(omega * x[0] - x[7]) / r, (x[6] + omega * x[1]) / r, x[8]])
    dw = np.array([rate * x[0] + omega * xdot[0], rate * x[1] + omega * xdot[1], 0.0]) / [r, r, 1.0]
    a0 = np.zeros(model.nv)
    a0[model.jnt_dofadr[model.joint("table_hinge").id]] = udot[0]
    a0[va + 3:va + 6] = rot.T @ (dw + np.cross(w, w_rot))
    return a0


def observe_mujoco(model, data):
    """Centre position, and the premises' measures: contact count, slip speed, friction use."""
    qa, va = model.joint("ball_free").qposadr[0], model.joint("ball_free").dofadr[0]
    out = {"centre_xy": data.qpos[qa:qa + 2].copy(), "contacts": float(data.ncon),
           "slip_speed": np.nan, "friction_use": np.nan}
    if data.ncon:
        c = data.contact[0].pos
        w = data.xmat[model.body("ball").id].reshape(3, 3) @ data.qvel[va + 3:va + 6]
        rate = data.qvel[model.joint("table_hinge").dofadr[0]]
        slip = data.qvel[va:va + 3] + np.cross(w, c - data.qpos[qa:qa + 3]) - rate * np.r_[-c[1], c[0], 0]
        f = np.empty(6)
        mujoco.mj_contactForce(model, data, 0, f)
        out.update(slip_speed=float(np.hypot(*slip[:2])),
                   friction_use=float(np.hypot(f[1], f[2]) / (data.contact[0].friction[0] * f[0])))
    return out


def observe_model(t, x, u, p):
    return {"centre_xy": np.asarray(x[:2], float)}


def closed_form(system, params):
    """The derivation's closed form: the centre circles a fixed point at Omega k/(1+k)."""
    sc = system.scenario_list[0]
    ref = system.simulate_reference(params, sc)
    m, r, i_c = params
    wc = OMEGA * (i_c / (m * r**2)) / (1 + i_c / (m * r**2))
    s = ref["state"]
    centres = s[:, :2] + np.c_[-s[:, 7], s[:, 6]] / wc              # c = p + z x v / w_c
    ang = np.unwrap(np.arctan2(*(s[:, :2] - centres[0])[:, ::-1].T))
    rate = np.polyfit(ref.time, ang, 1)[0]
    why = "closed form of the derivation, integrated by DOP853 at rtol 1e-12"
    return [judge(system.name, "closed_form", "Omega_k_over_1_plus_k", "analytic",
                  "orbit_rate_rel_error", abs(rate / wc - 1), Tolerance(1e-9, why), ref.wall_s),
            judge(system.name, "closed_form", "fixed_orbit_centre", "analytic",
                  "orbit_centre_drift_m", float(np.max(np.hypot(*(centres - centres[0]).T))),
                  Tolerance(1e-9, why), ref.wall_s)]


def rolling_timeconst(spec, dt, integrator):
    """Convergence study: the rolling contact's timeconst scales as 2 dt (MuJoCo's minimum)."""
    for name in ("table_top", "ball_geom"):
        spec.geom(name).solref = [2 * dt, 1.0]


ORBIT = Scenario("orbit", 10.0, 0.01, partial(OpenLoop, {"Omega": Step(OMEGA)}, 0.01),
                 "table at 1.5 rad/s; ball rolling from (0.4, 0) m at 0.1 m/s, spin 2 rad/s",
                 {"x": 0.4, "q0": 1.0, "v_y": 0.1, "omega_z": 2.0})
AIM = Tolerance(1e-4, "our aim, 1/500 of the ball radius over 10 s; measured residual: the "
                "soft friction constraint's slip Omega|v|/b (first order, 0.21 m/s x dt) and "
                "the penetration (second order)")

SYSTEM = register(ModelSystem(
    name="turntable", title="Ball on a turntable (user model through the public API)",
    citation="Worked example of this project: a uniform ball rolling without slip on a "
             "turntable, closed form after K. Weltner, Am. J. Phys. 47 (1979).",
    mjcf=HERE / "turntable.xml", model=MODEL,
    parameters={"m": "body:ball.mass[0]", "r": "geom:ball_geom.size[0]",
                "I_c": "body:ball.inertia[0]"},
    inputs={"Omega": "table_motor"},
    to_mujoco=to_mujoco, observe_mujoco=observe_mujoco, observe_model=observe_model,
    scenario_list=[ORBIT], tolerances={"centre_xy": AIM}, units={"centre_xy": "m"},
    premise_list=[
        Premise("contacts_min", lambda tr: tr["contacts"].min(),
                Tolerance(1.0, "contact kept: the ball never leaves the table", "min")),
        Premise("slip_speed_max_m_s", lambda tr: np.nanmax(tr["slip_speed"]),
                Tolerance(1e-3, "rolling without slip: 10x the soft constraint's creep "
                                "Omega|v|/b ~ 1e-4 m/s; a sliding ball exceeds it by orders"),
                lambda tr: f"t = {tr.time[np.argmax(np.nan_to_num(tr['slip_speed']) > 1e-3)]:.3g} s"),
        Premise("friction_use_max", lambda tr: np.nanmax(tr["friction_use"]),
                Tolerance(0.5, "inside the friction cone with a factor-2 margin"))],
    closed_form=closed_form,
    convergence=ConvergenceSpec(ORBIT, (2e-3, 1e-3, 5e-4, 2.5e-4), ("implicitfast",),
                                "centre_xy", "slip_speed", rolling_timeconst),
    animation_body="ball", ghost_bodies=("ball",),
    state_map_jacobian=map_jacobian, state_map_drift=map_drift,
    to_mujoco_many=partial(turntable_many.to_mujoco_many, _penetration),
    state_map_jacobian_many=turntable_many.map_jacobian_many,
    state_map_drift_many=turntable_many.map_drift_many,
    notes="**What limits the trajectory agreement (measured by `explain_residual.py`)**, where "
          "the equations agree (the tables above): MuJoCo's contact "
          "constraint leaves out the velocity-product term (Omega z x v for rolling on a turning "
          "table), so the soft friction constraint holds a slip Omega|v|/b, b = 2/(dmax "
          "timeconst); with timeconst = 2 dt its step average moves the orbit by k/(1+k) "
          "Omega|v| T dt/2 = 0.21 m/s x dt: the whole first-order error (5.357e-5 of 5.358e-5 m "
          "at dt = 2.5e-4 s). The second-order rest (3.7e-7 m) is the penetration shortening the "
          "rolling radius."))
