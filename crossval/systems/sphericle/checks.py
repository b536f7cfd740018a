"""Scenario-independent checks of the Sphericle: the printed formulas against the derivation.

Every printed formula of the paper (C. Camicia, F. Conticelli and A. Bicchi,
"Nonholonomic kinematics and dynamics of the Sphericle", IROS 2000; transcribed
in :mod:`analytic.sphericle.paper`) is compared with our derivation numerically
at seeded random states; each comparison becomes an :class:`Erratum` row whose
verdict is computed, and the headline numbers become derivation records.
"""
from __future__ import annotations

import time
from pathlib import Path
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from analytic.sphericle import dynamics as dyn
from analytic.sphericle import kinematics as kin
from analytic.sphericle import linear as lin
from analytic.sphericle import paper
from analytic.sphericle.derivation import kane_at, quadratic_coefficients
from analytic.sphericle.params import Params
from analytic.sphericle.rotations import cart_rotation, mat_to_quat, shell_rotation
from crossval.core.contract import Checks
from crossval.core.records import CaseRecord, Erratum, Tolerance, judge

from .scenarios import FREE_SWING_TILT, NAME, free_swing_energy_scale
M_NAMES = {(0, 0): "M11", (0, 1): "M12", (0, 2): "M13", (0, 3): "M14", (1, 1): "M22", (1, 2): "M23",
           (1, 3): "M24", (2, 2): "M33", (2, 3): "M34", (3, 3): "M44"}


@dataclass
class _Rows:
    rows: list[Erratum] = field(default_factory=list)

    def add(self, item, printed, derived, verdict, evidence, source="sec. 3.1"):
        self.rows.append(Erratum(NAME, source, item, printed, derived, verdict, evidence))


def checks(params: Params, mjcfs: Sequence = (), quick: bool = False) -> Checks:
    """The errata rows and the derivation records (from the disk cache while the derivation's
    sources and the parameters are unchanged: :mod:`crossval.core.checkcache`)."""
    import analytic.sphericle as analytic_package

    from crossval.core.checkcache import cached_checks, key_source
    source = key_source(NAME, [Path(analytic_package.__file__).parent, Path(__file__).resolve().parent],
                        params)
    return cached_checks(NAME, source, lambda: computed_checks(params))


def computed_checks(params: Params) -> Checks:
    """The errata rows and the derivation records, computed."""
    rows, records = errata(params)
    return Checks(records=records, errata=rows)


def errata(params: Params, n_states: int = 20, seed: int = 0) -> tuple[list[Erratum], list[CaseRecord]]:
    """Compare printed formulas with the derivation at seeded random states."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-1.4, 1.4, size=(n_states, 3))
    out = _Rows()
    err_m, tol = _mbar_rows(out, params, angles)
    _n_rows(out, params, angles)
    q = rng.uniform(-1.2, 1.2, size=(n_states, 6))
    _kinematic_rows(out, params, q)
    rank = _linear_rows(out, params)
    ctrl_rank, obs_rank = _eq18_rows(out, params, seed)
    wall = time.perf_counter() - t0
    cases = [judge(NAME, "derivation", "paper", "analytic", "printed_Mbar_max_abs_kg_m2", err_m, tol, wall,
                   note="h=0, I_ux=I_uy=0 assumed; tol = 1e-12 * (M_s rho^2 + I_s): round-off"),
             judge(NAME, "derivation", "analytic", "analytic", "ctrb_rank_12state", rank,
                   Tolerance(6, "paper's claim: 6", "min"), wall),
             judge(NAME, "derivation", "analytic", "analytic", "ctrb_rank_longitudinal", ctrl_rank,
                   Tolerance(4, "eq. 18 is completely controllable: full rank 4", "min"), wall),
             judge(NAME, "derivation", "analytic", "analytic", "obsv_rank_longitudinal", obs_rank,
                   Tolerance(4, "eq. 18 is observable with the paper's outputs: full rank 4", "min"), wall)]
    return out.rows, cases


def _mbar_rows(out: _Rows, params: Params, angles) -> tuple[float, float]:
    """M-bar entries, the cart-inertia erratum, gravity and V(q); returns (max error, tol)."""
    pp = paper.paper_assumption(params)
    p0, pfull, p_iu = dyn.param_tuple(pp), dyn.param_tuple(params), dyn.param_tuple(params.replace(com_offset=0.0))
    ms, is_, mu, rho, iz, g = (params.shell_mass, params.shell_inertia, params.cart_mass,
                               params.shell_radius, params.cart_inertia[2], params.gravity)
    err_m, err_m_full, err_m_iu = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4))
    err_g = 0.0
    for al, be, ga in angles:
        r = cart_rotation(al, be, ga)
        mp = paper.mbar_printed(al, be, ga, ms, is_, mu, rho, iz)
        mb, _, n2 = kane_at(r, np.zeros(4), p0)
        err_m = np.maximum(err_m, np.abs(mb - mp))
        err_m_full = np.maximum(err_m_full, np.abs(kane_at(r, np.zeros(4), pfull)[0] - mp))
        err_m_iu = np.maximum(err_m_iu, np.abs(kane_at(r, np.zeros(4), p_iu)[0] - mp))
        err_g = max(err_g, np.abs(n2 - paper.gravity_printed(al, be, ga, mu, rho, g)).max())
    tol = 1e-12 * (ms * rho ** 2 + is_)
    for (i, j), nm in M_NAMES.items():
        out.add(f"M-bar {nm}", "as printed (sec. 3.1)", "route A/B, h=0, I_ux=I_uy=0",
                "agrees" if err_m[i, j] <= tol else "erratum",
                f"max |derived - printed| = {err_m[i, j]:.2e} kg m^2 at {len(angles)} seeded random (alpha,beta,gamma); "
                f"with our full I_u and h={params.com_offset:g} m the difference is {err_m_full[i, j]:.3g}")
    iu_entries = [nm for (i, j), nm in M_NAMES.items() if err_m_iu[i, j] > tol]
    out.add("M-bar: cart inertia", "only I_uz appears; M33 = M_u rho^2",
            "M33 = M_u (rho-h)^2 + I_uy; I_ux, I_uy enter M11, M12, M13, M22, M23",
            "erratum" if iu_entries and err_m.max() <= tol else "agrees",
            "the printed M-bar matches the derivation exactly only with I_ux = I_uy = 0 (and h = 0), although "
            f"sec. 3 states a general diagonal I_u: with h = 0 and our I_u, entries {', '.join(iu_entries)} differ "
            f"(max {err_m_iu.max():.3g} kg m^2 = I_uy {params.cart_inertia[1]:g} in M33; compare M_u rho^2 = "
            f"{mu * rho ** 2:g})")
    out.add("gravity n''", "g rho M_u [s6 c7, s7, c6 s7 c8 - s6 s8, 0]", "same with rho -> rho - h",
            "agrees" if err_g <= 1e-12 * mu * g * rho else "erratum", f"max difference {err_g:.2e} N m (h = 0)")
    # middle expression -M_u g (k . r_u), k . r_u = rho - rho c6 c7, against the final one
    v_mid = np.array([-mu * g * (rho - rho * np.cos(a_) * np.cos(b_)) for a_, b_, _ in angles])
    v_fin = np.array([-mu * g * rho * np.cos(a_) * np.cos(b_) for a_, b_, _ in angles])
    v_spread = float(np.ptp(v_mid - v_fin))
    out.add("potential V(q)", "V = -M_u g (k . r_u) = -M_u g rho c6 c7",
            "V = +M_u g (k . r_u) = const - M_u g (rho-h) c6 c7",
            "erratum" if v_spread > 1e-9 * mu * g * rho else "agrees",
            f"typo in the middle term: -M_u g (k . r_u) and the final expression differ by a non-constant "
            f"(spread {v_spread:.3g} J over the random states; k . r_u = rho - rho c6 c7); the final expression and "
            "n'' are right (n'' printed agrees with +M_u g (k . r_u)); the sign could also be dropped in the OCR")
    return float(err_m.max()), tol


def _n_rows(out: _Rows, params: Params, angles) -> None:
    """The legible N_i(j,k) entries and the N_i(j,j) = 0 erratum."""
    p0 = dyn.param_tuple(paper.paper_assumption(params))
    mu, rho, iz = params.cart_mass, params.shell_radius, params.cart_inertia[2]
    err_n: dict[str, list[float]] = {}
    diag_max = np.zeros((4, 4))
    scale_n = 0.0
    for al, be, ga in angles:
        r = cart_rotation(al, be, ga)
        c = quadratic_coefficients(lambda nu: kane_at(r, nu, p0)[1])
        scale_n = max(scale_n, np.abs(c).max())
        for key, vals in paper.n_entries_printed(al, be, ga, mu, rho, iz).items():
            i, j, k = int(key[1]) - 1, int(key[3]) - 1, int(key[5]) - 1
            e = [abs(c[i, j, k] - v) for v in vals]
            err_n[key] = [max(x, y) for x, y in zip(err_n.get(key, [0.0] * len(vals)), e)]
        for i in range(4):
            for j in range(4):
                diag_max[i, j] = max(diag_max[i, j], abs(c[i, j, j]))
    for key in sorted(err_n):
        e = err_n[key]
        best = int(np.argmin(e))
        ok = e[best] <= 1e-12 * max(scale_n, 1e-300) + 1e-15
        variant = "" if len(e) == 1 else f" (OCR variant {best + 1} of {len(e)}; other: {max(e):.2e})"
        out.add(f"N {key}", "legible print" + variant, "coefficient of nu_j nu_k in n'_i (h=0, I_ux=I_uy=0)",
                "agrees" if ok else "erratum", f"max |derived - printed| = {e[best]:.2e} (scale {scale_n:.2e})")
    nz = [(i, j) for i in range(4) for j in range(4) if diag_max[i, j] > 1e-10 * scale_n]
    drift_printed = printed_n_energy_drift(params)
    out.add("N_i(j,j) (squared terms)", "N_i(j,k) = 0 for j >= k (no nu_j^2 terms)",
            "nonzero: " + ", ".join(f"N{i + 1}({j + 1},{j + 1}) up to {diag_max[i, j]:.3g}" for i, j in nz),
            "erratum" if nz else "agrees",
            "both derivation routes give centrifugal nu_j^2 terms; dropping them (printed N) breaks energy "
            f"conservation: free swing relative energy drift {drift_printed:.2e} vs {1e-12:.0e}-level with them; "
            "and our model with them matches MuJoCo (turning track <= 1e-4 m)")


def _kinematic_rows(out: _Rows, params: Params, q) -> None:
    """Eq. 3 (g1, g2), eq. 2 J_s and eq. 12 J_u."""
    rho = params.shell_radius
    viol_p = max(np.abs(kin.constraint_matrix(qq, rho) @ paper.g1_printed(qq, rho)).max() for qq in q)
    viol_d = max(np.abs(kin.constraint_matrix(qq, rho) @ kin.input_fields(qq, rho)[0]).max() for qq in q)
    out.add("eq. 3 g1, 4th entry (v')", "-sin(theta+psi) / (rho cos v)", "-sin(theta+psi) / rho",
            "erratum" if viol_p > 1e-6 and viol_d < 1e-12 else "agrees",
            f"with the printed entry the paper's own constraints are violated: max |A g1| = {viol_p:.3g} m/s per "
            f"m/s of u1 at random q; derived: {viol_d:.1e} (v' = cos psi w_sx - sin psi w_sy from J_s^-1). "
            "Could be OCR repeating the denominator; the formula as read is wrong", source="sec. 2")
    err_js, err_ju = jacobian_errors(q)
    out.add("eq. 2 J_s", "J_s printed", "composition rule on eq. 1", "agrees" if err_js < 1e-8 else "erratum",
            f"central differences of (dR_s/dq) R_s^T of eq. 1 against the printed J_s: max {err_js:.1e} at "
            f"{len(q)} random q (difference step 1e-6)", source="sec. 2")
    out.add("eq. 3 g2", "[0, 0, 0, 0, 1] (5 entries)", "[0, 0, 0, 0, 0, 1]", "ocr-noise",
            "q has 6 entries; theta' = u2 is the only effect of u2", source="sec. 2")
    out.add("eq. 12 J_u", "[[1,0,s_b],[0,c_a,-s_a c_b],[0,s_a,c_a c_b]]", "composition rule on R_x R_y R_z",
            "agrees" if err_ju < 1e-8 else "erratum",
            f"central differences of (dR_u/dq) R_u^T against the printed J_u: max {err_ju:.1e} at {len(q)} random "
            "angles", source="sec. 3")


def _linear_rows(out: _Rows, params: Params) -> int:
    """The 12-state linearization, F-bar's sign, the rank, xi_4; returns the rank."""
    pp = paper.paper_assumption(params)
    ms, is_, mu, rho, iz, g = (params.shell_mass, params.shell_inertia, params.cart_mass,
                               params.shell_radius, params.cart_inertia[2], params.gravity)
    # the paper's input convention (independent of the MJCF's sign choice): u_f forward
    # (+x_cart, Fbar_31 = -rho) and, for the F-bar row, the print's +rho
    a0, b0 = lin.full_linearization(pp.replace(input_map=((-rho, 0.0), (0.0, 1.0))))
    _, b_plus = lin.full_linearization(pp.replace(input_map=((rho, 0.0), (0.0, 1.0))))
    ap, bp = paper.linear_printed(ms, is_, mu, rho, iz, g)
    err_b_minus = float(np.abs(b0[:, 0] - bp[:, 0]).max())
    err_b_plus = float(np.abs(b_plus[:, 0] - bp[:, 0]).max())
    out.add("linearized A (12x12)", "sec. 3.2 (garbled; our reading of the print)",
            "route B at x = 0, h = 0, I_uy = 0", "agrees" if np.abs(a0 - ap).max() < 1e-9 else "erratum",
            f"max entry difference {np.abs(a0 - ap).max():.2e}; with our h and I_uy the nu rows change "
            "(h couples nu2 and nu3 through Mbar(0)); the OCR of A shows an extra all-zero row in its upper "
            "block (13 rows): read as layout noise, the 12 x 12 reading above is the one consistent with S(0) nu",
            source="sec. 3.2")
    out.add("linearized B", "nu3' = -u_f/(M_u rho), nu4' = u_tau/I_uz",
            "Mbar(0)^-1 Fbar with Fbar_31 = -rho (u_f forward = +x_cart)",
            "agrees" if np.abs(b0 - bp).max() < 1e-9 else "erratum",
            f"max entry difference {np.abs(b0 - bp).max():.2e}", source="sec. 3.2")
    out.add("F-bar sign of u_f", "Fbar = [0 0 rho 0; 0 0 0 1]^T", "Fbar_31 = -rho for u_f forward",
            "erratum" if err_b_plus > 1e-9 and err_b_minus < 1e-9 else "agrees",
            "with nu3 = w_uy, a cart driving forward (+x_cart, the unicycle direction of sec. 2) has "
            "w_uy < 0; the print's own linear B (-1/(M_u rho)) is Mbar(0)^-1 Fbar only with -rho "
            f"(max |B_derived - B_printed| of the u_f column: {err_b_minus:.2e} with -rho, {err_b_plus:.3g} with the "
            "printed +rho): the print is internally inconsistent", source="sec. 3")
    rank, rank0 = lin.controllability_rank(params), lin.controllability_rank(pp)
    out.add("rank [B AB ... A^11 B]", "6", f"{rank} (our parameters), {rank0} (h=0, I_uy=0)",
            "agrees" if rank == 6 and rank0 == 6 else "erratum",
            "exact rank with rational parameters (sympy); the uncontrollable part at x = 0 is the lateral "
            "roll subsystem (alpha, nu1, y, v), psi, and x - rho u", source="sec. 3.2")
    alpha_rate = a0[2] - a0[6]          # d/dt (x_3 - x_7) = d/dt (u - beta) in the 12-state A
    e11, e12 = -np.eye(12)[10], -np.eye(12)[11]
    xi4_derived = np.abs(alpha_rate - e11).max() < 1e-12
    xi4_printed = np.abs(alpha_rate - e12).max() < 1e-12
    out.add("xi_4 of eq. 18", "xi_4 = -x_12", "xi_4 = -x_11 (alpha' = u' - beta' = nu2 - (nu2 + nu3) = -nu3)",
            "erratum" if xi4_derived and not xi4_printed else "agrees",
            f"x_12 = nu4 = w_uz is the turn rate; the rows of the 12-state A give d/dt (x_3 - x_7) = -x_11 "
            f"(max |row - (-e_11)| {np.abs(alpha_rate - e11).max():.1e}, against -e_12: "
            f"{np.abs(alpha_rate - e12).max():.1g}); possibly an OCR misread of the digit (11 -> 12)",
            source="sec. 3.2")
    return rank


def _eq18_rows(out: _Rows, params: Params, seed: int) -> tuple[int, int]:
    """Eq. 18 (H, A31, A32, A33, B3, controllability, observability); returns the exact ranks."""
    al_, bl_ = lin.longitudinal_numeric(params, mu_theta=0.7, kind="acc")
    alp, blp = paper.longitudinal_printed(params.shell_mass, params.shell_inertia, params.cart_mass,
                                          params.shell_radius, params.com_offset, params.cart_inertia[1],
                                          params.gravity, 0.7)
    src = "sec. 3.2 eq. 18"
    out.add("eq. 18 H and A31, A32", "H = M_s rho^2 + M_u h^2 + I_s + I_uy; -+M_u (rho-h) g / H",
            "same (planar Lagrangian, theta eq. with alpha'' as input)",
            "agrees" if abs(al_[2, 0] - alp[2, 0]) < 1e-12 * abs(alp[2, 0]) else "erratum",
            f"A31 derived {al_[2, 0]:.6g}, printed {alp[2, 0]:.6g} 1/s^2; A32 {al_[2, 1]:.6g} vs {alp[2, 1]:.6g}",
            source=src)
    out.add("eq. 18 A33 (friction)", "+mu_theta / H", "-mu_theta / H",
            "erratum" if abs(al_[2, 2] - alp[2, 2]) > 1e-9 * abs(alp[2, 2]) else "agrees",
            f"a dissipative torque -mu_theta theta' gives -mu_theta/H (derived {al_[2, 2]:.4g} vs printed "
            f"{alp[2, 2]:.4g} at mu_theta = 0.7); the printed sign makes the friction anti-damping (or the OCR "
            "dropped a minus sign)", source=src)
    out.add("eq. 18 B3", "-(M_u h (rho-h) + I_uy) / H", "(I_uy - M_u h (rho-h)) / H",
            "erratum" if abs(bl_[2, 0] - blp[2, 0]) > 1e-9 * abs(blp[2, 0]) else "agrees",
            f"derived {bl_[2, 0]:.5g}, printed {blp[2, 0]:.5g}; the reaction of the cart's own spin inertia on "
            "the shell opposes the cart's absolute rotation b' = th' - al', so I_uy enters with +; "
            "cross-checked against the 12-state linearization (tests)", source=src)
    det_ok = same_expression(lin.longitudinal_ctrb_det(), lin.longitudinal_ctrb_det_closed_form(), seed)
    obs_generic = lin.longitudinal_observability_rank()
    ctrl_rank, obs_rank = lin.longitudinal_ranks_exact(params, 0.0, "acc")
    ctrl_rank_f, obs_rank_f = lin.longitudinal_ranks_exact(params, 0.0, "force")
    out.add("eq. 18 controllable / observable", "completely controllable; observable with alpha', alpha, alpha-theta",
            "det ctrb = -M_u g l [M_u g l (I_s + M_s rho^2 + M_u rho h)^2 + mu_theta^2 (I_uy - M_u h l)] / H^4"
            f" (equals sympy's det: {det_ok}); rank ctrb = {ctrl_rank}, rank obsv = {obs_rank} (our parameters, "
            f"mu_theta = 0); force-input variant: {ctrl_rank_f}, {obs_rank_f}; generic rank [C; CA] = {obs_generic}",
            "agrees" if ctrl_rank == 4 and obs_rank == 4 and obs_generic == 4 else "erratum",
            "the determinant is nonzero for every l = rho - h > 0 when mu_theta = 0; with mu_theta > 0 it "
            "vanishes only on the surface M_u g l (I_s + M_s rho^2 + M_u rho h)^2 = mu_theta^2 (M_u h l - I_uy)",
            source=src)
    return ctrl_rank, obs_rank


def angular_jacobian(rot, angles, eps: float = 1e-6) -> np.ndarray:
    """Columns: world angular velocity per unit rate of each angle, (dR/dq_k) R^T (central differences)."""
    r = rot(*angles)
    cols = []
    for k in range(3):
        d = np.zeros(3)
        d[k] = eps
        w = (rot(*(angles + d)) - rot(*(angles - d))) / (2 * eps) @ r.T
        cols.append([w[2, 1], w[0, 2], w[1, 0]])
    return np.array(cols).T


def jacobian_errors(qs) -> tuple[float, float]:
    """Max deviation of the printed J_s (eq. 2, = kin.shell_jacobian) and J_u (eq. 12)
    from the angular velocity of the charts, at the configurations ``qs`` (rows of 6:
    x, y, u, v, psi, theta; the last three also serve as alpha, beta, gamma)."""
    e_s = e_u = 0.0
    for q in qs:
        u, v, psi = q[2:5]
        e_s = max(e_s, np.abs(angular_jacobian(shell_rotation, q[2:5]) - kin.shell_jacobian(u, v, psi)).max())
        al, be, _ = q[3:6]
        ju = np.array([[1, 0, np.sin(be)], [0, np.cos(al), -np.sin(al) * np.cos(be)],
                       [0, np.sin(al), np.cos(al) * np.cos(be)]])
        e_u = max(e_u, np.abs(angular_jacobian(cart_rotation, q[3:6]) - ju).max())
    return float(e_s), float(e_u)


def same_expression(e1, e2, seed: int) -> bool:
    """Numeric identity check of two sympy expressions at seeded random positive values."""
    rng = np.random.default_rng(seed)
    syms = sorted(e1.free_symbols | e2.free_symbols, key=str)
    for _ in range(5):
        sub = {s: float(rng.uniform(0.1, 2.0)) for s in syms}
        a, b = float(e1.subs(sub)), float(e2.subs(sub))
        if abs(a - b) > 1e-10 * max(abs(a), abs(b), 1e-300):
            return False
    return True


def printed_n_energy_drift(params: Params) -> float:
    """Relative energy drift of a 3-s free swing of the model with the print's N_i(j,j) = 0
    (no nu_j^2 terms) - evidence for the N_i(j,j) erratum."""
    s0 = dyn.rest_state()
    s0[6:10] = mat_to_quat(cart_rotation(*FREE_SWING_TILT))
    states, _, _ = dyn.simulate(params, s0, np.zeros((60, 2)), 0.05, printed_n=True)
    e = np.array([dyn.energy(s, params) for s in states])
    return float(np.abs(e - e[0]).max() / free_swing_energy_scale(params))
