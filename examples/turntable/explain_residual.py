"""What limits the turntable's agreement, measured: Kane model vs MuJoCo, step by step.

The cross-validation itself runs through the public API (``turntable_system.py``,
``crossval --systems examples/turntable/turntable_system.py run turntable``).
This script goes further than the harness's hold-instant comparison: it
compares at every MuJoCo step, measures the contact slip and the penetration,
and attributes the difference to them (the mechanism behind the tolerance).
Run from the repository root::

    .venv/bin/python examples/turntable/explain_residual.py [--settings]

Protocol (SI units, radians; world z up, table top z = 0, rates positive
counter-clockwise seen from above):

* Parameters m, r, I_c come from the compiled MjModel (body "ball", geom
  "ball_geom"); nothing physical is written here.
* Input: the table rate Omega, held constant for the whole run (ctrl of the
  velocity servo "table_motor"; ``u_in = [Omega]`` on the analytic side, whose
  input rates are zero: ``input_rates="held"``). The table already spins at
  Omega at t = 0.
* Start: ball centre (x0, y0), velocity (vx0, vy0), spin omega_z0, and the
  rolling-consistent omega_x, omega_y; the MuJoCo ball starts at its static
  penetration (measured by a settle run), so the normal force is in balance.
* Compared: the centre's horizontal position at every MuJoCo step over 10 s.
* Reference integration: DOP853, rtol 1e-12, atol 1e-14 (its error against the
  closed-form circle is printed; it is ~1e-15 m, far below the aim).
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1]))
from turntable_model import derive  # noqa: E402

from analytic.mechanics import MechanicsModel  # noqa: E402

XML = HERE / "turntable.xml"
T_FINAL = 10.0
#: aim for the centre-position difference (m), with its reason
AIM_M, AIM_REASON = 1e-4, "our aim: 1e-4 m over 10 s, i.e. 1/500 of the 0.05 m ball radius"
STEPS = (2e-3, 1e-3, 5e-4, 2.5e-4)


@dataclass(frozen=True)
class Scenario:
    """Held table rate (rad/s) and the ball's start (m, m/s, rad/s)."""

    omega: float = 1.5
    x0: float = 0.4
    y0: float = 0.0
    vx0: float = 0.0
    vy0: float = 0.1
    wz0: float = 2.0


@dataclass(frozen=True)
class BallParams:
    """Read from the compiled MjModel: mass (kg), radius (m), inertia (kg m^2)."""

    m: float
    r: float
    i_c: float

    @property
    def k(self) -> float:
        return self.i_c / (self.m * self.r**2)


def read_params(model: mujoco.MjModel) -> BallParams:
    """Ball parameters from the model; refuses what the analytic model cannot represent."""
    ball, geom = model.body("ball"), model.geom("ball_geom")
    hinge, top = model.joint("table_hinge"), model.geom("table_top")
    inertia = ball.inertia
    checks = {
        "ball_geom must be a sphere": geom.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE,
        "ball_geom must be centred on the ball body": np.allclose(geom.pos, 0, atol=1e-12),
        "ball COM must be at its centre": np.allclose(ball.ipos, 0, atol=1e-12),
        "ball inertia must be isotropic": np.ptp(inertia) <= 1e-12 * inertia.max(),
        "table_hinge must be the world z axis": (np.allclose(hinge.axis, [0, 0, 1])
                                                 and np.allclose(hinge.pos, 0)),
        "table_top must be a cylinder with its top face at z = 0": (
            top.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
            and np.allclose(model.body("table").pos, 0)
            and np.isclose(top.pos[2] + top.size[1], 0, atol=1e-12)),
        "table_motor must be a velocity servo": _is_velocity_servo(model),
    }
    failed = [k for k, ok in checks.items() if not ok]
    if failed:
        raise ValueError("turntable.xml outside the analytic model: " + "; ".join(failed))
    return BallParams(float(ball.mass[0]), float(geom.size[0]), float(inertia[0]))


def _is_velocity_servo(model) -> bool:
    act = model.actuator("table_motor")
    kv = act.gainprm[0]
    return bool(kv > 0 and np.isclose(act.biasprm[2], -kv) and act.biasprm[1] == 0)


def variant(dt: float, **options) -> mujoco.MjModel:
    """The MJCF at timestep dt, rolling contact timeconst 2 dt (MuJoCo's refsafe minimum).

    ``options`` overrides fields of ``<option>`` (for the settings study).
    """
    spec = mujoco.MjSpec.from_file(str(XML))
    spec.option.timestep = dt
    for name in ("table_top", "ball_geom"):
        spec.geom(name).solref = [2 * dt, 1.0]
    for key, val in options.items():
        setattr(spec.option, key, val)
    return spec.compile()


def analytic_model() -> MechanicsModel:
    d = derive()
    return MechanicsModel.from_kane(d.kane, d.q, d.u, d.params, d.inputs,
                                    outputs=d.outputs, input_rates="held")


def analytic_run(model: MechanicsModel, prm: BallParams, sc: Scenario):
    """Dense DOP853 solution of the Kane model over [0, T_FINAL]."""
    x0 = [sc.x0, sc.y0, 1, 0, 0, 0, sc.vx0, sc.vy0, sc.wz0]
    p = [prm.m, prm.r, prm.i_c]
    sol = solve_ivp(model.rhs, (0, T_FINAL), x0, method="DOP853", rtol=1e-12, atol=1e-14,
                    dense_output=True, args=([sc.omega], p))
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol


def static_penetration(model: mujoco.MjModel, sc: Scenario) -> float:
    """Penetration (m) of the ball resting at its start on the still table after 0.5 s."""
    data = mujoco.MjData(model)
    adr = model.jnt_qposadr[model.joint("ball_free").id]
    data.qpos[adr:adr + 7] = [sc.x0, sc.y0, model.geom("ball_geom").size[0], 1, 0, 0, 0]
    for _ in range(int(round(0.5 / model.opt.timestep))):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return float(-data.contact[0].dist)


def mujoco_run(model: mujoco.MjModel, prm: BallParams, sc: Scenario) -> dict:
    """Simulate T_FINAL s; record centre, attitude, contact slip, penetration, servo error."""
    data = mujoco.MjData(model)
    qa = model.jnt_qposadr[model.joint("ball_free").id]
    va = model.jnt_dofadr[model.joint("ball_free").id]
    hv = model.jnt_dofadr[model.joint("table_hinge").id]
    depth = static_penetration(model, sc)
    data.qvel[hv] = sc.omega
    data.ctrl[model.actuator("table_motor").id] = sc.omega
    wx = (sc.omega * sc.x0 - sc.vy0) / prm.r
    wy = (sc.vx0 + sc.omega * sc.y0) / prm.r
    data.qpos[qa:qa + 7] = [sc.x0, sc.y0, prm.r - depth, 1, 0, 0, 0]
    data.qvel[va:va + 6] = [sc.vx0, sc.vy0, 0, wx, wy, sc.wz0]   # angular part: body frame
    n = int(round(T_FINAL / model.opt.timestep))
    raw = {k: np.zeros((n + 1, w)) for k, w in
           (("t", 1), ("pos", 3), ("v", 3), ("w_body", 3), ("xmat", 9), ("quat", 4),
            ("c", 3), ("depth", 1), ("rate", 1))}
    ball_id = model.body("ball").id
    for i in range(n + 1):
        mujoco.mj_step1(model, data)          # positions, contacts, velocities at data.time
        if data.ncon != 1:
            raise RuntimeError(f"{data.ncon} contacts at t = {data.time:.4f} s (expected 1)")
        raw["t"][i], raw["pos"][i] = data.time, data.qpos[qa:qa + 3]
        raw["v"][i] = data.qvel[va:va + 3]
        raw["w_body"][i], raw["xmat"][i] = data.qvel[va + 3:va + 6], data.xmat[ball_id]
        raw["quat"][i], raw["c"][i] = data.qpos[qa + 3:qa + 7], data.contact[0].pos
        raw["depth"][i], raw["rate"][i] = -data.contact[0].dist, data.qvel[hv]
        if i < n:
            mujoco.mj_step2(model, data)
    # slip: velocity of the ball's material point at MuJoCo's contact point minus the table's
    w = np.einsum("nij,nj->ni", raw["xmat"].reshape(-1, 3, 3), raw["w_body"])
    c, rate = raw["c"], raw["rate"][:, 0]
    table_v = np.c_[-rate * c[:, 1], rate * c[:, 0], np.zeros(n + 1)]
    slip = raw["v"] + np.cross(w, c - raw["pos"]) - table_v
    rec = {"t": raw["t"][:, 0], "xy": raw["pos"][:, :2], "v": raw["v"][:, :2], "spin": w[:, 2],
           "quat": raw["quat"], "slip": slip[:, :2], "depth": raw["depth"][:, 0],
           "servo": rate - sc.omega}
    gid = model.geom("ball_geom").id
    # damping of the soft friction constraint, b = 2 / (dmax timeconst) (MuJoCo's solref/solimp)
    rec["damping_b"] = 2.0 / (model.geom_solimp[gid][1] * model.geom_solref[gid][0])
    return rec


def slip_response(t, slip, prm: BallParams, omega: float) -> np.ndarray:
    """Centre displacement caused by a contact slip s(t) (m).

    With a slip s the rolling constraint reads ``v + w x (-r z) - Omega z x p = s``
    (horizontal parts) and momentum balance, ``m a = F``,
    ``I_c dw/dt = (-r z) x F``, integrates to ``(1 + 1/k) v = Omega z x p + s + C``, so
    the displacement obeys ``de/dt = w_c z x e + k/(1+k) s`` exactly
    (``w_c = Omega k/(1+k)``); integrated here with the exact rotation and the
    trapezoidal rule for s.
    """
    kk = prm.k / (1 + prm.k)
    wc = omega * kk
    e = np.zeros_like(slip)
    for i in range(1, len(t)):
        h = t[i] - t[i - 1]
        c, s = np.cos(wc * h), np.sin(wc * h)
        rot = np.array([[c, -s], [s, c]])
        e[i] = rot @ e[i - 1] + kk * h * 0.5 * (rot @ slip[i - 1] + slip[i])
    return e


def closed_form_check(sol, prm: BallParams, sc: Scenario) -> dict:
    """Analytic trajectory against the circle at rate Omega k/(1+k) about a fixed point."""
    wc = sc.omega * prm.k / (1 + prm.k)
    t = np.linspace(0, T_FINAL, 2001)
    x = sol.sol(t)
    p, v = x[:2].T, x[6:8].T
    zxv = np.c_[-v[:, 1], v[:, 0]]
    centres = p + zxv / wc                       # c = p + z x v / w_c
    ang = np.unwrap(np.arctan2(*(p - centres[0])[:, ::-1].T))
    rate = np.polyfit(t, ang, 1)[0]
    c0, rel0 = centres[0], np.array([sc.x0, sc.y0]) - centres[0]
    cf = np.array([c0 + [np.cos(wc * ti) * rel0[0] - np.sin(wc * ti) * rel0[1],
                         np.sin(wc * ti) * rel0[0] + np.cos(wc * ti) * rel0[1]] for ti in t])
    return {"k": prm.k, "rate": rate, "rate_expected": wc,
            "centre_drift": float(np.max(np.hypot(*(centres - c0).T))),
            "closed_form_error": float(np.max(np.hypot(*(p - cf).T))),
            "orbit_radius": float(np.hypot(*rel0)), "max_reach": float(np.max(np.hypot(*p.T)))}


def compare(rec: dict, sol, prm: BallParams, sc: Scenario) -> dict:
    """Error, attitude difference and the measured residual mechanisms of one MuJoCo run."""
    ref = sol.sol(rec["t"])
    diff = rec["xy"] - ref[:2].T
    err = np.hypot(*diff.T)
    q_an = ref[2:6].T / np.linalg.norm(ref[2:6], axis=0)[:, None]
    att = 2 * np.arccos(np.clip(np.abs(np.sum(q_an * rec["quat"], axis=1)), 0, 1))
    # With timeconst = 2 dt (b dt = 1/dmax ~ 1) each step's solve zeroes the slip at the
    # step's start configuration; it then grows linearly to the value sampled at the next
    # step: its average over the step is half the sampled slip.
    e_slip = slip_response(rec["t"], 0.5 * rec["slip"], prm, sc.omega)
    speed = np.hypot(*rec["v"].T)
    slip = np.hypot(*rec["slip"].T)
    depth, servo = float(np.median(rec["depth"])), float(np.abs(rec["servo"]).max())
    speed0 = float(np.hypot(sc.vx0, sc.vy0))
    return {"error": float(err.max()), "error_end": float(err[-1]),
            "spin_drift": float(np.abs(rec["spin"] - sc.wz0).max()),
            # the step-average slip s/2 turns the ball at s / (2 r) more than the model
            "attitude_from_slip": float(np.median(slip[1:]) / (2 * prm.r) * T_FINAL),
            "attitude": float(att.max()),
            "slip_median": float(np.median(slip[1:])),
            # a steady slip = (velocity-product term Omega |v|) / b: see the README
            "slip_ratio": float(np.median(slip[1:] * rec["damping_b"] / (sc.omega * speed[1:]))),
            "slip_part": float(np.hypot(*e_slip.T).max()),
            "remainder": float(np.hypot(*(diff - e_slip).T).max()),
            "depth": depth, "servo": servo,
            # as a drift of the orbit rate over the run (orbit radius |v0|/w_c):
            # rolling radius r - depth/2 -> k up by depth/r -> w_c off by w_c depth/(r (1 + k));
            # table rate off by at most servo -> w_c off by at most servo k/(1+k)
            "depth_effect": speed0 * T_FINAL * depth / (prm.r * (1 + prm.k)),
            "servo_effect": speed0 * T_FINAL * servo / sc.omega}


def order(steps, errors) -> float:
    """Least-squares slope of log(error) against log(dt)."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def settings_study(prm: BallParams, sol, sc: Scenario, dt: float) -> None:
    """Effect of the contact settings discussed in the MJCF, at timestep dt."""
    ref_xy = mujoco_run(variant(dt), prm, sc)["xy"]
    cases = {"as shipped": {}, "impratio 1 (default)": {"impratio": 1},
             "noslip_iterations 50": {"noslip_iterations": 50}, "pyramidal cone": {"cone": 0}}
    print(f"\nContact settings at dt = {dt:g} s (max centre-position differences, m)")
    print(f"{'setting':<22}{'vs analytic':>13}{'vs shipped':>13}{'wall s':>8}")
    for name, opts in cases.items():
        t0 = time.perf_counter()
        rec = mujoco_run(variant(dt, **opts), prm, sc)
        wall = time.perf_counter() - t0
        res = compare(rec, sol, prm, sc)
        other = float(np.max(np.hypot(*(rec["xy"] - ref_xy).T)))
        print(f"{name:<22}{res['error']:>13.3e}{other:>13.1e}{wall:>8.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", action="store_true", help="also run the contact-settings study")
    args = ap.parse_args(argv)
    sc = Scenario()
    model = mujoco.MjModel.from_xml_path(str(XML))
    prm = read_params(model)
    t0 = time.perf_counter()
    mm = analytic_model()
    sol = analytic_run(mm, prm, sc)
    t_an = time.perf_counter() - t0
    cf = closed_form_check(sol, prm, sc)
    print(f"Parameters from {XML.name}: m = {prm.m:g} kg, r = {prm.r:g} m,"
          f" I_c = {prm.i_c:g} kg m^2, k = I_c/(m r^2) = {prm.k:.6f}")
    print(f"Scenario: Omega = {sc.omega:g} rad/s held, start ({sc.x0:g}, {sc.y0:g}) m,"
          f" v ({sc.vx0:g}, {sc.vy0:g}) m/s, spin {sc.wz0:g} rad/s, {T_FINAL:g} s")
    print(f"\nAnalytic side (derive + integrate {t_an:.2f} s):")
    print(f"  orbit rate {cf['rate']:.12f} rad/s,"
          f" closed form Omega k/(1+k) = {cf['rate_expected']:.12f}"
          f" (2/7 Omega = {2 / 7 * sc.omega:.12f})")
    print(f"  orbit centre drift {cf['centre_drift']:.2e} m, distance to the closed-form circle"
          f" {cf['closed_form_error']:.2e} m, radius {cf['orbit_radius']:.4f} m,"
          f" max |p| {cf['max_reach']:.4f} m")
    t0 = time.perf_counter()
    rec = mujoco_run(model, prm, sc)
    t_mj = time.perf_counter() - t0
    res = compare(rec, sol, prm, sc)
    ok = res["error"] <= AIM_M
    print(f"\nMuJoCo (as shipped, dt = {model.opt.timestep:g} s, {t_mj:.2f} s wall):")
    print(f"  max centre-position difference {res['error']:.3e} m (aim {AIM_M:g} m: {AIM_REASON})"
          f" -> {'PASS' if ok else 'FAIL'}")
    print(f"  attitude difference max {res['attitude']:.2e} rad (step-average slip (s/2) / r x T:"
          f" {res['attitude_from_slip']:.2e} rad),"
          f" spin omega_z drift {res['spin_drift']:.1e} rad/s (free spin)")
    _print_mechanisms(res, sc)
    _convergence(prm, sol, sc)
    if args.settings:
        settings_study(prm, sol, sc, model.opt.timestep)
    return 0 if ok else 1


def _print_mechanisms(res: dict, sc: Scenario) -> None:
    print("  residual mechanisms (measured):")
    print(f"    contact slip at the steps {res['slip_median']:.3e} m/s = {res['slip_ratio']:.4f}"
          " x Omega |v| / b (b = 2/(dmax timeconst))")
    print(f"    -> centre drift of its step average {res['slip_part']:.3e} m"
          " (exact linear response)")
    print(f"    remainder after the slip drift {res['remainder']:.3e} m"
          " (second order in dt), against")
    print(f"    penetration {res['depth']:.2e} m, rolling radius r - depth/2 -> orbit phase drift"
          f" {res['depth_effect']:.3e} m")
    print(f"    servo speed error {res['servo']:.1e} rad/s -> at most {res['servo_effect']:.1e} m")


def _convergence(prm: BallParams, sol, sc: Scenario) -> None:
    print("\nConvergence in the MuJoCo timestep (rolling contact timeconst = 2 dt):")
    print(f"{'dt s':>10}{'error m':>12}{'slip drift m':>14}{'remainder m':>13}"
          f"{'penetration m':>15}{'slip/(Om|v|/b)':>16}{'wall s':>8}")
    errs, rems, slips = [], [], []
    for dt in STEPS:
        t0 = time.perf_counter()
        rec = mujoco_run(variant(dt), prm, sc)
        wall = time.perf_counter() - t0
        res = compare(rec, sol, prm, sc)
        errs.append(res["error"])
        rems.append(res["remainder"])
        slips.append(res["slip_part"])
        print(f"{dt:>10.3g}{res['error']:>12.3e}{res['slip_part']:>14.3e}{res['remainder']:>13.3e}"
              f"{res['depth_effect']:>15.3e}{res['slip_ratio']:>16.4f}{wall:>8.2f}")
    print(f"observed order: error {order(STEPS, errs):.3f}, slip drift {order(STEPS, slips):.3f},"
          f" remainder {order(STEPS, rems):.3f}")


if __name__ == "__main__":
    sys.exit(main())
