"""The Sphericle's judged comparisons of a scenario's finished runs.

Tolerances are explained in :mod:`.scenarios`: step doubling (candidate
``mujoco``), the sharp check against the Richardson-extrapolated twin
(candidate ``mujoco(richardson)``), contact floors, and our track aim.
Premises and the device records are in :mod:`.premises`.
"""
from __future__ import annotations

import numpy as np

from analytic.sphericle.params import Params
from analytic.sphericle.rotations import (cart_charts, quat_conj, quats_mul, quats_to_mats, rotation_angles,
                                          shell_charts, shell_rotations)
from crossval.core.contract import Comparison, Runs, Scenario
from crossval.core.metrics import motion, richardson, step_doubling_estimate
from crossval.core.records import Tolerance

from . import convergence
from . import scenarios as sc
from .premises import device_comparisons
from .sides import (ANALYTIC, CHART, DOUBLED, KINEMATIC, LINEAR, MUJOCO, PRINTED_N, RICHARDSON, SMALL,
                    SMALL_DOUBLED, kinematic_inputs)


# -- observables of a run ------------------------------------------------------------------
def states(traj) -> np.ndarray:
    """The 14-state layout [x, y, q_s, q_u, nu] of a dynamic run, (n+1, 14)."""
    return np.hstack([traj["xy"], traj["shell_quat"], traj["cart_quat"], traj["nu"]])


def orientation_errors(sa: np.ndarray, sb: np.ndarray):
    """Geodesic angles [rad] between the shell and between the cart orientations of two runs."""
    rs = rotation_angles(quats_to_mats(sa[:, 2:6]), quats_to_mats(sb[:, 2:6]))
    ru = rotation_angles(quats_to_mats(sa[:, 6:10]), quats_to_mats(sb[:, 6:10]))
    return rs, ru


def cart_pitch(s: np.ndarray) -> np.ndarray:
    """Cart pitch beta (Fig. 3 chart) [rad]."""
    return cart_charts(quats_to_mats(s[:, 6:10]))[:, 1]


def cart_tilt(s: np.ndarray) -> np.ndarray:
    """Angle between the cart's radial axis e3 and the vertical [rad]."""
    return np.arccos(np.clip(quats_to_mats(s[:, 6:10])[:, 2, 2], -1, 1))


def total_rotation(quats: np.ndarray) -> float:
    """Sum of the geodesic angles between consecutive orientations [rad]."""
    r = quats_to_mats(quats)
    return float(np.sum(rotation_angles(r[:-1], r[1:])))


def variation(x) -> float:
    """Total variation max_k sum_t |x_k(t+1) - x_k(t)| of sampled observables (columns)."""
    x = np.asarray(x, float)
    return float(np.abs(np.diff(x, axis=0)).sum(0).max())


def path_length(xy) -> float:
    """Length of the sampled floor track [m]."""
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def rms(x) -> float:
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def contact_rel(traj, params: Params) -> float:
    """Contact floor of a run, relative: delta / rho (see :mod:`.scenarios`)."""
    return float(traj["penetration"].max() / params.shell_radius)


def quat_extrapolate(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """Richardson for orientations: q_a (x) conj(q_b) (x) q_a, i.e. R_a R_b^T R_a
    (R_a = R* exp(e dt), R_b = R* exp(2 e dt) -> R*, up to O(e^2 dt^2) commutators)."""
    q = quats_mul(quats_mul(qa, quat_conj(qb)), qa)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def richardson_states(m: np.ndarray, m2: np.ndarray) -> np.ndarray:
    """dt -> 0 extrapolation of a twin's states ``m`` (dt) and ``m2`` (2 dt): positions and
    quasi-velocities by :func:`crossval.core.metrics.richardson` (order 1), orientations
    by :func:`quat_extrapolate`."""
    s = m.copy()
    s[:, :2] = richardson(m2[:, :2], m[:, :2], 1.0)
    s[:, 10:14] = richardson(m2[:, 10:14], m[:, 10:14], 1.0)
    s[:, 2:6] = quat_extrapolate(m[:, 2:6], m2[:, 2:6])
    s[:, 6:10] = quat_extrapolate(m[:, 6:10], m2[:, 6:10])
    return s


def estimate(m2: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Step-doubling estimate of the dt run's error (order 1): |obs(dt) - obs(2 dt)|."""
    return step_doubling_estimate(m2, m, 1.0)


# -- what a judged record bounds -----------------------------------------------------------
def moved(x) -> float:
    """How far the reference's observable moves from its start, in the metric's own norm: the
    largest component (a vector's max-abs figures) or, for ``(n, 2)`` positions, the distance
    (:func:`crossval.core.metrics.motion`)."""
    x = np.asarray(x, float)
    return motion(np.abs(x - x[:1]).reshape(len(x), -1).max(axis=1))


def _turned_matrices(r) -> float:
    r = np.asarray(r, float)
    return motion(rotation_angles(r, np.broadcast_to(r[:1], r.shape)))


def turned(quats) -> float:
    """The largest rotation [rad] of a sampled orientation from its first: what an orientation
    error of a candidate that never turned would be."""
    return _turned_matrices(quats_to_mats(np.asarray(quats, float)))


# -- records --------------------------------------------------------------------------------
def value(reference: str, candidate: str, metric: str, v: float, tol: Tolerance,
          wall: float | None = None, scale: float | None = None) -> Comparison:
    """A comparison whose value has been measured on the runs already; ``scale``: the magnitude
    of what a ``"max"`` tolerance bounds (a tolerance not below it fails, saying so)."""
    v = float(v)
    return Comparison(reference, candidate, metric, lambda runs, v=v: v, sc.plain(tol), wall_s=wall,
                      scale=None if scale is None else (lambda runs, s=float(scale): s))


def comparisons(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """The judged pairs of one of the four scenarios (by name), then its device records."""
    build = {"straight": straight, "turning": turning, "kinematic": kinematic,
             "free_swing": free_swing}[scenario.name]
    return build(params, scenario, runs) + device_comparisons(params, scenario, runs)


def _sharp(metric: str, v: float, est: float, floor: float, wall: float, note: str = "",
           scale: float | None = None) -> Comparison:
    return value(ANALYTIC, RICHARDSON, metric, v, sc.richardson(est, floor, note), wall, scale)


def straight(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """Straight roll: position, shell rate, cart pitch; the small input against the linear model."""
    m, m2, a = states(runs[MUJOCO]), states(runs[DOUBLED]), states(runs[ANALYTIC])
    wall = runs[MUJOCO].wall_s + runs[DOUBLED].wall_s
    dx = np.abs(a[:, :2] - m[:, :2]).max(1)
    dnu = np.abs(a[:, 10:12] - m[:, 10:12]).max(1)
    pitch = cart_pitch(m)
    dpitch = np.abs(cart_pitch(a) - pitch)
    rel = contact_rel(runs[MUJOCO], params)
    est_x = estimate(m2[:, :2], m[:, :2]).max()
    est_w = estimate(m2[:, 10:12], m[:, 10:12]).max()
    est_p = estimate(cart_pitch(m2), pitch).max()
    ref, cand, info = ANALYTIC, MUJOCO, sc.informational()
    mr = richardson_states(m, m2)
    sx, sw, sp = moved(a[:, :2]), moved(a[:, 10:12]), moved(cart_pitch(a))
    return [value(ref, cand, "shell_x_max_abs_m", dx.max(), sc.step_doubling(est_x, rel * np.abs(m[:, :2]).max()),
                  scale=sx),
            value(ref, cand, "shell_x_rms_m", rms(dx), info),
            value(ref, cand, "shell_angvel_max_abs_rad_s", dnu.max(),
                  sc.step_doubling(est_w, rel * np.abs(m[:, 10:12]).max()), scale=sw),
            value(ref, cand, "shell_angvel_rms_rad_s", rms(dnu), info),
            value(ref, cand, "cart_pitch_max_abs_rad", dpitch.max(), sc.step_doubling(est_p, rel * np.abs(pitch).max()),
                  scale=sp),
            value(ref, cand, "cart_pitch_rms_rad", rms(dpitch), info),
            _sharp("shell_x_max_abs_m", np.abs(a[:, :2] - mr[:, :2]).max(), est_x, rel * path_length(m[:, :2]), wall,
                   scale=sx),
            _sharp("shell_angvel_max_abs_rad_s", np.abs(a[:, 10:12] - mr[:, 10:12]).max(), est_w,
                   rel * variation(m[:, 10:12]), wall, scale=sw),
            _sharp("cart_pitch_max_abs_rad", np.abs(cart_pitch(a) - cart_pitch(mr)).max(), est_p,
                   rel * variation(pitch[:, None]), wall, scale=sp)] + (small_input(params, runs) if LINEAR in runs else [])


def small_input(params: Params, runs: Runs) -> list[Comparison]:
    """The straight input x 0.1 on the twin against the linear longitudinal (force-input) model.

    Tolerance: the neglected terms are relative O(beta^2) (sin b - b ~ b^3/6, centrifugal
    l b'^2), bound beta_max^2 x signal peak, plus 1.5 x the integrator error estimated by
    step doubling of this small-pulse run.
    """
    from analytic.sphericle import linear as lin    # sympy behind it: only where the linear model runs

    def xi(traj):
        return lin.longitudinal_state(traj["xy"], traj["cart_quat"], traj["nu"], params)
    xi_lin, xi_mj, xi_mj2 = runs[LINEAR]["xi"], xi(runs[SMALL]), xi(runs[SMALL_DOUBLED])
    rho = params.shell_radius
    wall = runs[SMALL].wall_s + runs[SMALL_DOUBLED].wall_s + runs[LINEAR].wall_s
    pitch_max = float(np.abs(xi_mj[:, 0] - xi_mj[:, 1]).max())
    dth = np.abs(xi_lin[:, 0] - xi_mj[:, 0]) * rho
    dpi = np.abs((xi_lin[:, 0] - xi_lin[:, 1]) - (xi_mj[:, 0] - xi_mj[:, 1]))
    est_th = np.abs(xi_mj2[:, 0] - xi_mj[:, 0]).max() * rho
    est_pi = np.abs((xi_mj2[:, 0] - xi_mj2[:, 1]) - (xi_mj[:, 0] - xi_mj[:, 1])).max()
    tol_x = pitch_max ** 2 * np.abs(xi_mj[:, 0]).max() * rho + sc.STEP_DOUBLING_FACTOR * est_th
    tol_p = pitch_max ** 3 + sc.STEP_DOUBLING_FACTOR * est_pi
    peak = np.abs(runs[SMALL].inputs["drive_forward"]).max()
    return [value(LINEAR, MUJOCO, "small_shell_x_max_abs_m", dth.max(), Tolerance(
                tol_x, f"{peak:.2g} N pulse, |beta|max={pitch_max:.3g} rad; tol = beta_max^2 rho theta_max "
                       f"(linearization) + 1.5 x step-doubling est {est_th:.3g} m (integrator)"), wall,
                  scale=moved(xi_lin[:, 0]) * rho),
            value(LINEAR, MUJOCO, "small_cart_pitch_max_abs_rad", dpi.max(), Tolerance(
                tol_p, f"tol = beta_max^3 (linearization) + 1.5 x step-doubling est {est_pi:.3g} rad (integrator)"),
                wall, scale=moved(xi_lin[:, 0] - xi_lin[:, 1]))]


def turning(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """Turning: floor track (our aim), quasi-velocities, orientations, the chart pole."""
    m, m2, a = states(runs[MUJOCO]), states(runs[DOUBLED]), states(runs[ANALYTIC])
    ref, cand, info = ANALYTIC, MUJOCO, sc.informational()
    i8 = min(int(round(sc.TRACK_WINDOW / scenario.hold_period)), len(a) - 1)
    track = np.hypot(*(a[:, :2] - m[:, :2]).T)
    dist8 = float(np.sum(np.hypot(*np.diff(a[:i8 + 1, :2], axis=0).T)))
    dist = float(np.sum(np.hypot(*np.diff(a[:, :2], axis=0).T)))
    dnu = np.abs(a[:, 10:14] - m[:, 10:14])
    es, eu = orientation_errors(a, m)
    est_nu = estimate(m2[:, 10:14], m[:, 10:14])
    est_s, est_u = orientation_errors(m2, m)
    rel = contact_rel(runs[MUJOCO], params)
    rot_total = total_rotation(a[:, 2:6])
    nu_max = np.abs(m[:, 10:14]).max(0)
    v_an = shell_charts(quats_to_mats(a[:, 2:6]))[:, 1]
    out = [
        value(ref, cand, "track_max_abs_m", track.max(),
              sc.with_note(sc.TRACK_AIM, f"whole run 0-{scenario.t_final:g} s, travel {dist:.3f} m"),
              scale=motion(a[:, :2])),
        value(ref, cand, "track_8s_max_abs_m", track[:i8 + 1].max(),
              sc.with_note(sc.TRACK_AIM, f"window 0-{i8 * scenario.hold_period:g} s (where the aim was first "
                                         f"stated), travel {dist8:.3f} m"), scale=motion(a[:i8 + 1, :2])),
        value(ref, cand, "track_8s_rms_m", rms(track[:i8 + 1]), sc.informational("window 0-8 s")),
        value(ref, cand, "shell_angvel_max_abs_rad_s", dnu[:, :2].max(),
              sc.step_doubling(est_nu[:, :2].max(), rel * nu_max[:2].max()), scale=moved(a[:, 10:12])),
        value(ref, cand, "shell_angvel_rms_rad_s", rms(dnu[:, :2]), info),
        value(ref, cand, "cart_relrate_max_abs_rad_s", dnu[:, 2:].max(),
              sc.step_doubling(est_nu[:, 2:].max(), rel * nu_max[2:].max()), scale=moved(a[:, 12:14])),
        value(ref, cand, "cart_relrate_rms_rad_s", rms(dnu[:, 2:]), info),
        value(ref, cand, "shell_orientation_max_rad", es.max(), sc.step_doubling(est_s.max(), rel * rot_total),
              scale=turned(a[:, 2:6])),
        value(ref, cand, "shell_orientation_rms_rad", rms(es), info),
        value(ref, cand, "cart_orientation_max_rad", eu.max(), sc.step_doubling(est_u.max(), rel * rot_total),
              scale=turned(a[:, 6:10])),
        value(ref, cand, "cart_orientation_rms_rad", rms(eu), info),
        value(ref, ref, "shell_rotation_total_rad", rot_total,
              sc.informational("total rotation angle of the shell (large rotations exercised)")),
        value(ref, ref, "chart_v_max_abs_rad", float(np.max(np.abs(v_an))), sc.informational(
            f"|v| of the (u, v, psi) chart (eq. 1) reached, at t = {np.argmax(np.abs(v_an)) * scenario.hold_period:.2f} s "
            f"(pi/2 = 1.5708 is the singularity; start v = {v_an[0]:.3f}: the shell's initial orientation is chosen to reach it)")),
        value("timing", "analytic", "analytic_wall_s", runs[ANALYTIC].wall_s, info, runs[ANALYTIC].wall_s),
        value("timing", "mujoco", "mujoco_wall_s", runs[MUJOCO].wall_s, info, runs[MUJOCO].wall_s),
    ]
    out += turning_sharp(params, m, m2, a, i8, rel, rot_total, runs[MUJOCO].wall_s + runs[DOUBLED].wall_s)
    if PRINTED_N in runs:
        pn = runs[PRINTED_N]
        track_pn = np.hypot(*(pn["xy"] - m[:len(pn.time), :2]).T)
        out.append(value(PRINTED_N, cand, "track_8s_max_abs_m", track_pn.max(), sc.PRINTED_N_DETECTED, pn.wall_s))
    return out + convergence.comparisons(ref, runs[ANALYTIC], runs[MUJOCO], runs, i8, value)


def turning_sharp(params, m, m2, a, i8, rel, rot_total, wall) -> list[Comparison]:
    """The turning run against the Richardson-extrapolated twin."""
    mr = richardson_states(m, m2)
    track_r = np.hypot(*(a[:, :2] - mr[:, :2]).T)
    dnu_r = np.abs(a[:, 10:14] - mr[:, 10:14])
    es_r, eu_r = orientation_errors(a, mr)
    est_x = np.hypot(*(m2[:, :2] - m[:, :2]).T)
    est_nu = estimate(m2[:, 10:14], m[:, 10:14])
    est_s, est_u = orientation_errors(m2, m)
    return [_sharp("track_8s_max_abs_m", track_r[:i8 + 1].max(), est_x[:i8 + 1].max(),
                   rel * path_length(m[:i8 + 1, :2]), wall, scale=motion(a[:i8 + 1, :2])),
            _sharp("shell_angvel_max_abs_rad_s", dnu_r[:, :2].max(), est_nu[:, :2].max(),
                   rel * variation(m[:, 10:12]), wall, scale=moved(a[:, 10:12])),
            _sharp("cart_relrate_max_abs_rad_s", dnu_r[:, 2:].max(), est_nu[:, 2:].max(),
                   rel * variation(m[:, 12:14]), wall, scale=moved(a[:, 12:14])),
            _sharp("shell_orientation_max_rad", es_r.max(), est_s.max(), rel * rot_total, wall,
                   scale=turned(a[:, 2:6])),
            _sharp("cart_orientation_max_rad", eu_r.max(), est_u.max(), rel * rot_total, wall,
                   scale=turned(a[:, 6:10]))]


def kinematic(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """Kinematic model (eq. 3) fed with the twin's odometry (see :func:`.sides.kinematic_inputs`).

    The kinematic model keeps the cart at the bottom; a cart tilted so that its radial
    axis e3 has the horizontal part e3_h puts the contact point rho e3_h away from the
    odometry point. Compared: the raw track (bound rho x tilt), the track corrected by
    -rho (e3_h(t) - e3_h(0)) (exact up to the contact floor), the shell orientation
    (bound: tilt; the rolling holonomy of the offset path is not corrected), and the
    chart form of eq. 3 (g1, g2) against the global integration.
    """
    mj, k, qc = runs[MUJOCO], runs[KINEMATIC], runs[CHART]["q"]
    m = states(mj)
    rho = params.shell_radius
    e3_h = kinematic_inputs(mj, scenario.hold_period)[3]
    wall = mj.wall_s + k.wall_s + runs[CHART].wall_s
    track = np.hypot(*(k["xy"] - m[:, :2]).T)
    track_c = np.hypot(*(k["xy"] - (m[:, :2] - rho * (e3_h - e3_h[0]))).T)
    es = rotation_angles(k["shell_rotation"], quats_to_mats(m[:, 2:6]))
    chart_err = float(rotation_angles(shell_rotations(qc[:, 2:5]), k["shell_rotation"]).max())
    chart_err_xy = float(np.abs(qc[:, :2] - k["xy"]).max())
    tilt = cart_tilt(m)
    path_len = path_length(m[:, :2])
    floor = contact_rel(mj, params) * path_len
    # quasi-static error bound: a cart tilted by tau displaces the contact point by rho*tau
    # relative to the odometry (exact in the planar case: x = int u1 dt + rho beta); the
    # orientation error is the same angle tau.
    ref, cand = KINEMATIC, MUJOCO
    return [
        value(ref, cand, "track_max_abs_m", track.max(), Tolerance(
            1.5 * rho * tilt.max(), f"raw; tol = 1.5 rho * max cart tilt ({tilt.max():.3g} rad): the kinematic model "
            "puts the cart at the bottom, a tilted cart shifts the contact point by rho e3_h against the odometry "
            "(1.5: the tilt's maximum need not coincide with the error's)"), wall, scale=motion(k["xy"])),
        value(ref, "mujoco(tilt-corrected)", "track_max_abs_m", track_c.max(), Tolerance(
            sc.FLOOR_FACTOR * floor, f"MuJoCo contact point minus rho (e3_h(t) - e3_h(0)); tol = {sc.FLOOR_FACTOR:g} "
            f"x contact floor (delta/rho x path length {path_len:.3f} m = {floor:.3g} m); a 1e-4 relative error in "
            "u1 gives 4.9e-5 m"), wall, scale=motion(k["xy"])),
        value(ref, cand, "track_rms_m", rms(track), sc.informational(), wall),
        value(ref, cand, "shell_orientation_max_rad", es.max(), Tolerance(
            1.5 * tilt.max(), "tol = 1.5 * max cart tilt (physical bound: the shell orientation lags the odometry "
            "by the cart's tilt; the rolling holonomy of the offset path is not corrected)"), wall,
            scale=_turned_matrices(k["shell_rotation"])),
        value(ref, cand, "shell_orientation_rms_rad", rms(es), sc.informational(), wall),
        value("analytic:kinematic(global)", CHART, "chart_vs_global_orientation_max_rad", chart_err, Tolerance(
            1e-8, f"eq. 3 integrated in the (u, v, psi) chart with the derived g1, g2 against the quaternion "
                  f"form, same inputs (|v| <= {np.abs(qc[:, 3]).max():.2f}); tol: DOP853 rtol 1e-10 over "
                  f"{len(qc) - 1} restarts; xy difference {chart_err_xy:.1e} m"), wall,
            scale=_turned_matrices(k["shell_rotation"])),
        value(MUJOCO, MUJOCO, "cart_tilt_max_rad", tilt.max(), sc.informational(), mj.wall_s)]


def free_swing(params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
    """Free swing: energy on both sides, and the sharp comparison of the two sides (the only
    run with a large cart roll, the one most sensitive to I_ux)."""
    mj, mj2, an = runs[MUJOCO], runs[DOUBLED], runs[ANALYTIC]
    m, m2, a = states(mj), states(mj2), states(an)
    wall = mj.wall_s + mj2.wall_s
    scale = sc.free_swing_energy_scale(params)
    e_an, e_m, e_m2 = an["energy"], mj["energy"], mj2["energy"]
    drift_mj = float(np.abs(e_m - e_m[0]).max() / scale)
    est_e = float(estimate(e_m2 - e_m2[0], e_m - e_m[0]).max() / scale)
    damper_loss = float(params.side_slip_damping * np.sum(mj["side_slip_rate"][1:] ** 2) * mj.meta["timestep"]
                        / scale)
    mr = richardson_states(m, m2)
    rel = contact_rel(mj, params)
    drift_r = float(np.abs(richardson(e_m2 - e_m2[0], e_m - e_m[0], 1.0)).max() / scale)
    est_nu = estimate(m2[:, 10:14], m[:, 10:14])
    est_s, est_u = orientation_errors(m2, m)
    es_r, eu_r = orientation_errors(a, mr)
    dnu_r = np.abs(a[:, 10:14] - mr[:, 10:14])
    rot_u, rot_s = total_rotation(a[:, 6:10]), total_rotation(a[:, 2:6])
    energy_r = Tolerance(sc.RICHARDSON_EST_FACTOR * est_e + sc.FLOOR_FACTOR * damper_loss,
                         f"drift of 2 E(dt) - E(2dt); tol = {sc.RICHARDSON_EST_FACTOR:g} x est {est_e:.3g} + "
                         f"{sc.FLOOR_FACTOR:g} x damper dissipation {damper_loss:.3g}: the extrapolated MuJoCo model "
                         "conserves energy as the analytic one does (the raw record only shows first-order convergence)")
    return [
        _sharp("track_max_abs_m", np.hypot(*(a[:, :2] - mr[:, :2]).T).max(),
               np.hypot(*(m2[:, :2] - m[:, :2]).T).max(), rel * path_length(m[:, :2]), wall,
               scale=motion(a[:, :2])),
        _sharp("shell_angvel_max_abs_rad_s", dnu_r[:, :2].max(), est_nu[:, :2].max(), rel * variation(m[:, 10:12]),
               wall, scale=moved(a[:, 10:12])),
        _sharp("cart_relrate_max_abs_rad_s", dnu_r[:, 2:].max(), est_nu[:, 2:].max(), rel * variation(m[:, 12:14]),
               wall, scale=moved(a[:, 12:14])),
        _sharp("shell_orientation_max_rad", es_r.max(), est_s.max(), rel * rot_s, wall, scale=turned(a[:, 2:6])),
        _sharp("cart_orientation_max_rad", eu_r.max(), est_u.max(), rel * rot_u, wall,
               "floor: rel x total cart rotation", scale=turned(a[:, 6:10])),
        value(MUJOCO, RICHARDSON, "energy_rel_drift_mujoco", drift_r, energy_r, wall),
        value(ANALYTIC, ANALYTIC, "energy_rel_drift_analytic", float(np.ptp(e_an) / scale),
              sc.with_note(sc.ANALYTIC_ENERGY, "max-min of T+V over 5 s / initial swing energy"), an.wall_s),
        value(MUJOCO, MUJOCO, "energy_rel_drift_mujoco", drift_mj, sc.with_note(
            sc.step_doubling(est_e, damper_loss), "max |E(t)-E(0)| over 5 s / initial swing energy; floor = damper "
            "dissipation kv int w_ux^2 dt / swing energy"), wall),
        value(ANALYTIC, MUJOCO, "track_max_abs_m", np.hypot(*(a[:, :2] - m[:, :2]).T).max(),
              sc.step_doubling(np.hypot(*(m2[:, :2] - m[:, :2]).T).max(), rel * path_length(m[:, :2])), wall,
              scale=motion(a[:, :2]))]
