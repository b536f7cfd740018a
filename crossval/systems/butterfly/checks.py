"""Scenario-independent checks: the measured chord ripple of the capsule chain and the errata.

Errata source: Z. A. O. Murad, "Alternate representation of butterfly robot", MSc thesis,
NTNU, Department of Engineering Cybernetics, 2018 (eqs. 5.13-5.27); the numbers in the
evidence are computed here (:mod:`analytic.butterfly.thesis`), not typed in.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from analytic.butterfly import reduced, thesis
from crossval.core.contract import Checks
from crossval.core.mjcf import load_model
from crossval.core.records import CaseRecord, Erratum, Tolerance, judge

from .mjcf_geometry import centre_locus_ripple

NAME = "butterfly"
SOURCE = "Murad 2018, NTNU MSc thesis"
RIPPLE = Tolerance(2e-6, "a tenth of the 2e-5 m position aim")
SPLIT_SEED = 20240611
SPLIT_STATES = 2000


def checks(params, mjcfs, quick: bool = False) -> Checks:
    """:func:`computed_checks`, from the disk cache while the sources, the parameters and the
    MJCF file are unchanged (:mod:`crossval.core.checkcache`)."""
    import analytic.butterfly as analytic_package

    from crossval.core.checkcache import cached_checks, key_source
    source = key_source(NAME, [Path(analytic_package.__file__).parent, Path(__file__).resolve().parent],
                        params, files=[mjcfs[0]])
    return cached_checks(NAME, source, lambda: computed_checks(params, mjcfs[0]))


def computed_checks(params, mjcf: str | Path) -> Checks:
    """The geometry records of the MJCF and the errata rows (with their measured numbers)."""
    splits = velocity_split_residuals(params)
    records, ripple = geometry_records(params, mjcf)
    return Checks(records=records, errata=errata(params, splits),
                  data=dict(velocity_splits=splits, ripple=ripple))


def geometry_records(params, path: str | Path) -> tuple[list[CaseRecord], tuple]:
    """Measured chord ripple of the capsule chain (ball-centre locus against the exact path):
    the records and the measurement ``(beta [rad], ripple [m])`` at 8000 outline angles."""
    t0 = time.perf_counter()
    model = load_model(path)
    beta, ripple = centre_locus_ripple(model, params, n_samples=8000)
    concave = params.outline.dnormal_angle(beta) < 0
    wall = time.perf_counter() - t0
    note = (f"{params.n_pieces} capsules per plate; the in-plane lever arm to the contact is rho "
            "exactly for every piece, so the rolling radius is not changed by the piece radius")
    tol = Tolerance(RIPPLE.limit, f"{RIPPLE.reason}; {note}")
    return [judge(NAME, "geometry", "exact_centre_path", "capsule_chain", "centre_locus_ripple_max_abs_m",
                  np.abs(ripple).max(), tol, wall),
            judge(NAME, "geometry", "exact_centre_path", "capsule_chain", "centre_locus_ripple_concave_max_abs_m",
                  np.abs(ripple[concave]).max(), Tolerance(None, "concave dips (creases at the vertices)"), wall)], \
        (beta, ripple)


def velocity_split_residuals(params, n: int = SPLIT_STATES, seed: int = SPLIT_SEED) -> dict:
    """Both exact splits of the ball-centre velocity against model 1's sympy Jacobian J q' [m/s].

    Returns the largest residual of split (a) (absolute spin, frame term at the contact point),
    of split (b) (relative spin, frame term at the centre), and of the mixed form, at ``n``
    seeded random states; plus the frame-term direction and delta errors of the printed 5.24.
    """
    _, out = reduced.compiled("centre")
    pv = params.vector()
    th, be, thd, bed = thesis.seeded_states(n, seed)
    v = np.empty((n, 2))
    for i, state in enumerate(zip(th, be, thd, bed)):
        j00, j01, j10, j11 = out(*state, *pv)[6:10]
        v[i] = (j00 * state[2] + j01 * state[3], j10 * state[2] + j11 * state[3])
    split = thesis.velocity_splits(params.outline, params.rho, th, be, thd, bed)
    scale = np.abs(v).max()
    res = {k: float(np.abs(split[k] - v).max()) for k in ("contact", "centre", "mixed")}
    direction = thesis.eq_5_24_direction_error(th, be)
    return dict(n=n, seed=seed, scale=float(scale), **res,
                direction_median=float(np.median(direction)),
                delta_max=float(thesis.eq_5_24_delta_error(params.outline, params.rho, th, be).max()))


def errata(params, splits: dict | None = None) -> list[Erratum]:
    """The thesis's printed constraints against the exact geometry (numbers measured here)."""
    o = params.outline
    splits = velocity_split_residuals(params) if splits is None else splits
    offset = thesis.offset_constraint_errors(o, params.rho, params.ball_radius)
    tangent = thesis.tangent_angle_errors(o)
    beta = np.linspace(-np.pi, np.pi, 20001)
    arc_gap = o.centre_path_perimeter - o.outline_perimeter
    # 5.20: beta from the horizontal (thesis text) fed into delta(.) of eq. 4.2 (from the vertical)
    swap = np.abs(o.delta(np.pi / 2 - beta) - o.delta(beta)).max()
    e522 = thesis.eq_5_22_errors(o, params.rho)
    return [
        Erratum(NAME, SOURCE, "eq. 5.13 inertia matrix", "diag(J_p, m_b, m_b, J_b)",
                "diag(J_f, m, m, J_b) (+0 for beta)", "agrees", "same kinetic energy 5.5; used as model 2's M"),
        Erratum(NAME, SOURCE, "eq. 5.14 gravity vector", "[0 0 m_b g 0]", "m g on the vertical ball coordinate",
                "agrees", "q ordered [theta_p, x_b, y_b, theta_b]"),
        Erratum(NAME, SOURCE, "eq. 5.20 beta", "atan2(y_b/x_b), 'the angle between the ball and the horizontal plane'",
                "atan2(x_b, z_b): eq. 4.2 measures beta from the frame's vertical axis", "erratum",
                "the one-argument atan2 is notation, but the angle is not: the text and atan2(y/x) measure it from "
                "the horizontal while delta(.) of eq. 4.2 (used in 5.17) takes it from the vertical, so 5.17 reads "
                f"delta(pi/2 - alpha) = a + b cos 2 alpha instead of delta(alpha): up to 2b = {swap*1e3:.1f} mm off"),
        Erratum(NAME, SOURCE, "eqs. 5.16-5.19 offset constraint",
                "R_c - (delta(alpha) + r), alpha = polar angle of ball",
                "[x_b, z_b] = R(theta) (c(beta) + rho n(beta)), beta = footpoint, rho = sqrt(R^2 - d^2)", "erratum",
                f"radial offset instead of normal offset: {offset['rho']*1e3:.3f} mm off the exact centre path even "
                f"with r = rho; with r = ball radius R {offset['R']*1e3:.3f} mm (max over the outline)"),
        Erratum(NAME, SOURCE, "eq. 5.21 first non-slip constraint", "s - theta_b r = const (s outline arc length)",
                "rho (phi_b - theta_p) - s_p(beta) = const (s_p ball-centre path arc length)", "erratum",
                f"wrong arc length (s_p - s_c = rho (gamma - gamma_0); a full lap differs by 2 pi rho = "
                f"{arc_gap*1e3:.2f} mm), the frame rotation is missing, r instead of rho; the correct constraint "
                "IS integrable (holonomic). Dynamic evidence: model 1 with the outline arc length misses MuJoCo "
                "by mm (record model1:outline-rule)"),
        Erratum(NAME, SOURCE, "eq. 5.22 its rate form",
                "sqrt(x_b'^2 + y_b'^2) - delta(beta) theta_p' - theta_b' r = 0",
                "rho (omega_b - theta_p') = s_p'(beta) beta' (signed, relative to the frame)", "erratum",
                "not the derivative of 5.21: the frame-relative rate s' is replaced by the unsigned world "
                "speed of the ball centre minus the magnitude delta theta_p' (right only if the two velocities "
                "are parallel and the ball moves forward), and r stands for rho. Read as favourably as "
                f"possible (r = rho, delta at the footpoint), at {e522['n']} seeded random states it gives the "
                f"wrong spin sign in {e522['sign']*100:.0f} % and a median relative spin error of "
                f"{e522['median']*100:.0f} %; its non-integrability is a consequence of the unsigned speed"),
        Erratum(NAME, SOURCE, "eqs. 5.26-5.27 contact tangent angle",
                "tan(xi_p) = delta'(theta_p); xi = xi_p + beta + theta_p",
                "tan(mu) = delta'(beta) / delta(beta), normal angle gamma = beta - mu (frame)", "erratum",
                f"two errors in 5.26: read literally (derivative at the frame angle theta_p) the angle is off by "
                f"{tangent['level']:.3f} rad with the frame level and up to {tangent['literal']:.3f} rad over frame "
                f"angles; even at beta, not dividing by delta leaves {tangent['at_beta']:.3f} rad. "
                "5.27 adds theta_p to beta, which by 5.19-5.20 is already the inertial angle (alpha + theta_p): "
                "theta_p is counted twice, an error of theta_p itself (up to pi over a turn)"),
        _erratum_5_24(params, splits),
    ]


def _erratum_5_24(params, s: dict) -> Erratum:
    """Eqs. 5.24-5.25, corrected: the frame term belongs at the contact point."""
    o = params.outline
    if max(s["contact"], s["centre"]) > 1e-12 * max(s["scale"], 1.0):
        raise RuntimeError(f"derivation check failed: the velocity splits disagree with model 1's Jacobian: {s}")
    return Erratum(
        NAME, SOURCE, "eqs. 5.24-5.25 second non-slip constraint",
        "x_b' = theta_b' r sin(xi) - delta(beta) theta_p' sin(theta_p)",
        "v_P = rho omega_b t + theta' e_y x C (omega_b absolute spin, C = R(theta) delta(beta_c) e_r(beta_c) the "
        "contact point); equivalently rho (omega_b - theta') t + theta' e_y x P with the relative spin",
        "erratum",
        "with the absolute spin theta_b' as printed, the frame term belongs at the contact point and the printed "
        f"magnitude delta theta' is right (|e_y x C| = delta(beta_c); both exact splits match model 1's J q' to "
        f"{max(s['contact'], s['centre']):.1e} m/s at {s['n']} seeded random states, velocities up to "
        f"{s['scale']:.2f} m/s; the frame term at the ball centre goes with the relative spin, and mixing the "
        f"two is off by rho theta': {s['mixed']:.3f} m/s there). What is wrong: the direction "
        "[sin theta_p, cos theta_p] should be perpendicular to C (e_y x C); its angle to it is arccos|sin beta_c|, "
        f"90 deg with the ball in a dip (e.g. frame level, upper dip: vertical instead of horizontal, "
        f"{o.delta(0.0):.4f} theta' either way), median {np.degrees(s['direction_median']):.0f} deg over the "
        "states; delta is evaluated at the ball's inertial polar angle (eqs. 5.19-5.20) instead of the contact's "
        f"frame angle (up to {s['delta_max']*1e3:.1f} mm off); r stands where rho belongs; xi comes from the "
        "flawed eqs. 5.26-5.27")
