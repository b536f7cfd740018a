"""Symbolic dynamics of the Sphericle, by two independent routes.

Model (ours, generalizing the paper's sec. 3 by the COM offset h)::

    shell : centre r_s = [x, y, rho], mass M_s, isotropic inertia I_s, angular
            velocity w_s (world) with w_sz = 0, rolling: dx/dt = rho w_sy,
            dy/dt = -rho w_sx
    cart  : orientation R_u (columns e1 forward, e2 axle, e3 radial-in), COM
            r_u = r_s - l e3 with l = rho - h, inertia diag(I_ux, I_uy, I_uz),
            angular velocity w_u = w_s + nu_3 e2 + nu_4 e3 (the wheels forbid a
            relative rotation about e1: w_ux = 0)
    quasi-velocities (eq. 13): nu = [w_sx, w_sy, w_uy, w_uz]
    equations:  Mbar(R_u) dnu/dt + n1(R_u, nu) + n2(R_u) = Fbar u

Route A (``kane``): Kane's equations / projected Newton-Euler in rotation-matrix
form. Velocities are linear in nu with partial velocities V(R_u), W(R_u); the
derivative of R_u is w_u^ R_u. Polynomial in the entries of R_u: no chart, no
singularity. This route feeds the fast right-hand side.

Route B (``lagrange``): the paper's route in generalized coordinates
q = [x, y, u, v, psi, alpha, beta, gamma] with Euler-angle charts: kinetic energy
T(q, dq/dt) -> M(q), velocity terms c(q, dq/dt) from the Lagrange equations,
potential V(q); then dq/dt = S(q) nu and projection with S^T (eqs. 6-9):
Mbar = S^T M S, n1 = S^T (M dS/dt nu + c), n2 = S^T dV/dq.

Both routes are lambdified (numpy, cse) and compared numerically at seeded random
states in the tests; no giant simplify() is attempted.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from .params import PARAM_NAMES


def _params():
    return sp.symbols(" ".join(PARAM_NAMES), positive=True)


def _skew(w):
    return sp.Matrix([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def _ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def _rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


# ----------------------------------------------------------------------------
# Route A: Kane's method in rotation-matrix form
# ----------------------------------------------------------------------------
def kane_symbolic(r: sp.Matrix | None = None):
    """Mbar, n1, n2 as sympy expressions in R_u entries (or a given R_u), nu, params.

    With ``r`` None (R_u as 9 symbols) the result is derived once per version of this
    package's sources and read from the disk cache afterwards (:func:`.cache.cached_sympy`).

    Returns
    -------
    dict with keys ``R`` (3x3 symbols or the given matrix), ``nu`` (4 symbols),
    ``params``, ``Mbar`` (4x4), ``n1`` (4x1, quadratic in nu), ``n2`` (4x1, gravity),
    ``energy`` (T + V, V = M_u g z_cart up to a constant).
    """
    return dict(_kane_cached()) if r is None else _kane(r)


_KANE_KEYS = ("R", "nu", "params", "Mbar", "n1", "n2", "energy")


@lru_cache(maxsize=None)
def _kane_cached() -> dict:
    from .cache import cached_sympy
    vals = cached_sympy("kane", lambda: tuple(_kane(None)[k] for k in _KANE_KEYS))
    out = dict(zip(_KANE_KEYS, vals))
    out["params"] = tuple(out["params"])
    return out


def _kane(r: sp.Matrix | None):
    """The derivation of :func:`kane_symbolic`."""
    rho, m_s, i_s, m_u, l, ix, iy, iz, g = p = _params()
    if r is None:
        r = sp.Matrix(3, 3, sp.symbols("r0:9", real=True))
    nu = sp.Matrix(sp.symbols("nu1:5", real=True))
    e2, e3 = r[:, 1], r[:, 2]
    zero = sp.zeros(3, 1)
    ex, ey = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0])
    w_s_part = sp.Matrix.hstack(ex, ey, zero, zero)                     # W_s
    v_s_part = rho * sp.Matrix([[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 0]])  # V_s
    w_u_part = sp.Matrix.hstack(ex, ey, e2, e3)                         # W_u
    d = -l * e3                                                          # COM from centre
    v_u_part = v_s_part - _skew(d) * w_u_part                            # v_u = v_s + w_u x d
    w_u = w_u_part * nu
    e2dot, e3dot = w_u.cross(e2), w_u.cross(e3)
    w_u_dot_part = sp.Matrix.hstack(zero, zero, e2dot, e3dot)           # dW_u/dt
    d_dot = -l * e3dot
    v_u_dot_part = -_skew(d_dot) * w_u_part - _skew(d) * w_u_dot_part    # dV_u/dt
    inertia_world = r * sp.diag(ix, iy, iz) * r.T
    mbar = (m_s * v_s_part.T * v_s_part + i_s * w_s_part.T * w_s_part
            + m_u * v_u_part.T * v_u_part + w_u_part.T * inertia_world * w_u_part)
    n1 = (m_u * v_u_part.T * (v_u_dot_part * nu)
          + w_u_part.T * (inertia_world * (w_u_dot_part * nu) + w_u.cross(inertia_world * w_u)))
    n2 = -v_u_part.T * sp.Matrix([0, 0, -m_u * g])
    energy = ((nu.T * mbar * nu)[0, 0] / 2 - m_u * g * l * e3[2])
    return dict(R=r, nu=nu, params=p, Mbar=mbar, n1=n1, n2=n2, energy=energy)


@lru_cache(maxsize=None)
def kane_functions():
    """Lambdified route A: ``mbar(R9, P)``, ``n1(R9, nu, P)``, ``n2(R9, P)``, ``energy(R9, nu, P)``.

    ``R9`` is R_u flattened row-major, ``P`` the parameter tuple in PARAM_NAMES order.
    """
    s = kane_symbolic()
    rs, nus, ps = list(s["R"]), list(s["nu"]), list(s["params"])
    mods = ["numpy"]
    return dict(
        mbar=sp.lambdify((rs, ps), s["Mbar"], mods, cse=True),
        n1=sp.lambdify((rs, nus, ps), s["n1"], mods, cse=True),
        n2=sp.lambdify((rs, ps), s["n2"], mods, cse=True),
        energy=sp.lambdify((rs, nus, ps), s["energy"], mods, cse=True),
    )


# ----------------------------------------------------------------------------
# Route B: Lagrange in generalized coordinates + null-space projection
# ----------------------------------------------------------------------------
def lagrange_symbolic():
    """M(q), c(q, qd), dV/dq, S(q) and d(S nu)/dq in the paper's coordinates.

    q = [x, y, u, v, psi, alpha, beta, gamma]; R_s of eq. 1, R_u of Fig. 3,
    angular-velocity Jacobians from the composition rule (not copied from the print).
    """
    rho, m_s, i_s, m_u, l, ix, iy, iz, g = p = _params()
    q = sp.Matrix(sp.symbols("x y u v psi alpha beta gamma", real=True))
    qd = sp.Matrix(sp.symbols("xd yd ud vd psid alphad betad gammad", real=True))
    nu = sp.Matrix(sp.symbols("nu1:5", real=True))
    x, y, u, v, psi, al, be, ga = q
    r_s = sp.diag(1, -1, -1) * _rz(psi) * _rx(v) * _ry(-u)
    r_u = _rx(al) * _ry(be) * _rz(ga)

    # world angular velocity of a product of elementary rotations
    # R = R_a(q1) R_b(q2) R_c(q3):  w = q1' a + q2' R_a b + q3' R_a R_b c  (composition rule;
    # the tests check it against central differences of (dR/dt) R^T and the print)
    ex, ey, ez = sp.Matrix([1, 0, 0]), sp.Matrix([0, 1, 0]), sp.Matrix([0, 0, 1])
    flip = sp.diag(1, -1, -1)                        # R_x(pi)
    j_s = sp.Matrix.hstack(-(flip * _rz(psi) * _rx(v) * ey),   # d/du   (R_y(-u): axis -j)
                           flip * _rz(psi) * ex,               # d/dv
                           flip * ez)                          # d/dpsi
    j_u = sp.Matrix.hstack(ex, _rx(al) * ey, _rx(al) * _ry(be) * ez)
    w_s = j_s * qd[2:5, 0]
    w_u = j_u * qd[5:8, 0]
    com = sp.Matrix([x, y, rho]) - l * r_u[:, 2]
    com_dot = com.jacobian(q) * qd
    w_body = r_u.T * w_u
    kin = (m_s * (qd[0] ** 2 + qd[1] ** 2) / 2 + i_s * (w_s.T * w_s)[0, 0] / 2
           + m_u * (com_dot.T * com_dot)[0, 0] / 2
           + (w_body.T * sp.diag(ix, iy, iz) * w_body)[0, 0] / 2)
    pot = m_u * g * com[2]
    mass = sp.hessian(kin, qd)
    p_mom = mass * qd
    c_vec = p_mom.jacobian(q) * qd - sp.Matrix([kin]).jacobian(q).T
    dv_dq = sp.Matrix([pot]).jacobian(q).T
    # dq/dt = S(q) nu  (eq. 8), S built from its definition, not the print
    w_s_nu = sp.Matrix([nu[0], nu[1], 0])
    w_u_nu = w_s_nu + nu[2] * r_u[:, 1] + nu[3] * r_u[:, 2]
    sdot_q = sp.Matrix.vstack(sp.Matrix([rho * nu[1], -rho * nu[0]]),
                              j_s.LUsolve(w_s_nu), j_u.LUsolve(w_u_nu))
    s_mat = sdot_q.jacobian(nu)
    ds_nu_dq = sdot_q.jacobian(q)            # d(S nu)/dq, so (dS/dt) nu = ds_nu_dq @ S nu
    return dict(q=q, qd=qd, nu=nu, params=p, J_s=j_s, J_u=j_u, R_s=r_s, R_u=r_u,
                M=mass, c=c_vec, dVdq=dv_dq, S=s_mat, dSnu_dq=ds_nu_dq, T=kin, V=pot)


@lru_cache(maxsize=None)
def lagrange_functions():
    """Lambdified route B pieces: M(q,P), c(q,qd,P), dVdq(q,P), S(q,P), dSnu(q,nu,P), J_s, J_u."""
    s = lagrange_symbolic()
    q, qd, nu, p = list(s["q"]), list(s["qd"]), list(s["nu"]), list(s["params"])
    mods = ["numpy"]
    return dict(
        M=sp.lambdify((q, p), s["M"], mods, cse=True),
        c=sp.lambdify((q, qd, p), s["c"], mods, cse=True),
        dVdq=sp.lambdify((q, p), s["dVdq"], mods, cse=True),
        S=sp.lambdify((q, p), s["S"], mods, cse=True),
        dSnu=sp.lambdify((q, nu, p), s["dSnu_dq"], mods, cse=True),
        J_s=sp.lambdify((q,), s["J_s"], mods),
        J_u=sp.lambdify((q,), s["J_u"], mods),
    )


def lagrange_projected(q: np.ndarray, nu: np.ndarray, pvals) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Route B evaluated numerically: (Mbar, n1, n2) at generalized coordinates q."""
    f = lagrange_functions()
    s_mat = np.asarray(f["S"](q, pvals), float)
    qd = s_mat @ nu
    mass = np.asarray(f["M"](q, pvals), float)
    sdot_nu = np.asarray(f["dSnu"](q, nu, pvals), float) @ qd
    mbar = s_mat.T @ mass @ s_mat
    n1 = s_mat.T @ (mass @ sdot_nu + np.asarray(f["c"](q, qd, pvals), float).ravel())
    n2 = s_mat.T @ np.asarray(f["dVdq"](q, pvals), float).ravel()
    return mbar, n1, n2


@lru_cache(maxsize=None)
def kane_fused():
    """One lambdified function (math module, shared cse) returning the 20 numbers
    [Mbar (16, row-major), n1 + n2 (4)] at (R9, nu, P): the fast path of the rhs."""
    s = kane_symbolic()
    rs, nus, ps = list(s["R"]), list(s["nu"]), list(s["params"])
    expr = list(s["Mbar"]) + list(s["n1"] + s["n2"])
    return sp.lambdify((rs, nus, ps), expr, "math", cse=True)


@lru_cache(maxsize=None)
def kane_fused_printed_n():
    """As :func:`kane_fused` but with the squared terms nu_j^2 removed from n1, i.e. the
    paper's claim N_i(j,k) = 0 for j >= k. Only for demonstrating that erratum."""
    s = kane_symbolic()
    rs, nus, ps = list(s["R"]), list(s["nu"]), list(s["params"])
    expr = list(s["Mbar"]) + list(drop_squared_terms(s["n1"], nus) + s["n2"])
    return sp.lambdify((rs, nus, ps), expr, "math", cse=True)


def drop_squared_terms(n1: sp.Matrix, nus) -> sp.Matrix:
    """``n1`` (quadratic in ``nus``) without its nu_j^2 terms: the print's N_i(j,j) = 0."""
    squared = sp.zeros(n1.rows, 1)
    for j, nj in enumerate(nus):
        squared += n1.subs({nk: 0 for k, nk in enumerate(nus) if k != j})
    return n1 - squared


def kane_at(r_u: np.ndarray, nu: np.ndarray, pvals) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Route A evaluated numerically: (Mbar, n1, n2) at cart orientation R_u."""
    f = kane_functions()
    r9 = np.asarray(r_u, float).ravel()
    return (np.asarray(f["mbar"](r9, pvals), float),
            np.asarray(f["n1"](r9, nu, pvals), float).ravel(),
            np.asarray(f["n2"](r9, pvals), float).ravel())


def quadratic_coefficients(n1_of_nu) -> np.ndarray:
    """Upper-triangular coefficients N_i(j,k), j <= k, of a quadratic form n1(nu).

    ``n1_of_nu(nu) -> (4,)``. Returns C (4, 4, 4) with n1_i = sum_{j<=k} C[i,j,k] nu_j nu_k.
    """
    e = np.eye(4)
    diag = [np.asarray(n1_of_nu(e[j])) for j in range(4)]
    c = np.zeros((4, 4, 4))
    for j in range(4):
        c[:, j, j] = diag[j]
        for k in range(j + 1, 4):
            c[:, j, k] = np.asarray(n1_of_nu(e[j] + e[k])) - diag[j] - diag[k]
    return c
