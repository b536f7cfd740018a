"""Model 2: the thesis's Cartesian excess coordinates with constraints and Lagrange multipliers.

Coordinates (thesis eq. 4.1 with x_p = y_p = 0, plus the contact parameter)::

    q = [theta_p, x_b, z_b, phi_b, beta]        (5 coordinates, 3 constraints, 2 DOF)
    M = diag(J_f, m, m, J_b, 0)                 (thesis eq. 5.13; beta is massless)
    Q = [u - c theta_p', 0, -m g, 0, 0]         (thesis eqs. 5.9-5.12, 5.14)

Holonomic constraints (exact; see :mod:`.geometry` for the derivation)::

    Phi_1,2 = [x_b, z_b] - R(theta_p) p(beta)          offset along the NORMAL
    Phi_3   = rho (phi_b - theta_p) - s_p(beta)        no slip (integrable!)

The massless excess coordinate beta is the footpoint of the ball centre on the
outline; it replaces the thesis's beta = atan2(x_b, y_b) - theta_p (the polar angle
of the ball centre), which is not the contact point's angle.

Index-1 form with Baumgarte stabilisation (alpha in 1/s)::

    [ M  -G^T ] [q'']   [ Q                                  ]
    [ G   0   ] [lam] = [ -G'q' - 2 alpha G q' - alpha^2 Phi ]

M q'' = Q + G^T lam, so lam[0:2] is the in-plane contact force of the plates on
the ball (world x, z): its normal and tangential components are the contact forces.
The KKT matrix is regular although M is singular (G's beta column is non-zero).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import generated

N_Q = 5
ALPHA = 200.0      # Baumgarte rate, 1/s (both constraint-error poles at -alpha)


@lru_cache(maxsize=None)
def derive():
    """Symbolic q, q' (5,), G (3x5), G'q' (3,), the world ball centre P (2,) and normal n_world (2,).

    sympy is imported here (a cache miss of :mod:`.generated` only), not with the module."""
    import sympy as sp

    from . import symbolic as S
    k = S.kinematics()
    x, z, phi = sp.symbols("x_b z_b phi_b", real=True)
    xd, zd, phid = sp.symbols("x_b_dot z_b_dot phi_b_dot", real=True)
    q = sp.Matrix([S.th, x, z, phi, S.be])
    qd = sp.Matrix([S.thd, xd, zd, phid, S.bed])
    P = k["P"]
    # Phi_3 = rho (phi - th) - s_p(beta); only its derivative s_p' is needed symbolically.
    G = sp.zeros(3, 5)
    G[0:2, :] = sp.Matrix([x, z]).jacobian(q) - P.jacobian(q)
    G[2, 0], G[2, 3], G[2, 4] = -S.rho, S.rho, -k["speed_p"]
    Gdqd = (G * qd).jacobian(q) * qd
    return dict(q=q, qd=qd, G=G, Gdqd=Gdqd, P=P, n_world=k["n_world"])


@lru_cache(maxsize=None)
def compiled():
    """G (3x5, row-major 15-tuple), G'q' (3,) and (P_x, P_z, n_x, n_z) as fast ``math`` functions of
    (q, q', *params) resp. (theta, beta, *params): :func:`derive` printed as ``lambdify(cse=True)``
    prints it, cached on disk by :mod:`.generated` (a warm start does not derive)."""
    ns = generated.python_module("model2")
    return ns["G"], ns["Gd"], ns["P"]


def compiled_rhs():
    """Numba ``rhs(t, x, u, p, out)`` of model 2 (x = [q, q'] (10,), u = [tau] N m,
    p = :func:`parameter_vector`), for :mod:`analytic.held`; the arithmetic of :func:`make_rhs`."""
    return generated.compiled_rhs("model2")


def parameter_vector(params, alpha: float = ALPHA) -> np.ndarray:
    """``p`` of :func:`compiled_rhs`: ``params.vector()``, alpha [1/s], gamma(0) [rad] and the
    outline's arc-length Fourier coefficients [m] (for the residual Phi_3)."""
    return generated.parameter_vector("model2", params, alpha)


def constraint_residual(params, x):
    """Phi(q) (3,) for state x = [q, q'] (10,), m."""
    _, _, fP = compiled()
    pv = params.vector()
    th, xb, zb, phi, be = x[:5]
    Px, Pz, _, _ = fP(th, be, *pv)
    sp_ = params.outline.centre_path_arc_length(be)
    return np.array([xb - Px, zb - Pz, params.rho * (phi - th) - sp_])


def consistent_state(params, theta, beta, theta_dot, beta_dot, phi0=None):
    """Model-2 state on the constraint manifold from reduced coordinates."""
    _, _, fP = compiled()
    pv = params.vector()
    Px, Pz, _, _ = fP(theta, beta, *pv)
    phi = theta + params.outline.centre_path_arc_length(beta) / params.rho if phi0 is None else phi0
    x = np.array([theta, Px, Pz, phi, beta, theta_dot, 0.0, 0.0, 0.0, beta_dot])
    # velocities from G q' = 0 with theta', beta' given
    fG, _, _ = compiled()
    G = np.array(fG(*x, *pv)).reshape(3, 5)
    # unknowns x', z', phi': G[:, [1,2,3]] v = -G[:, [0,4]] [theta', beta']
    v = np.linalg.solve(G[:, 1:4], -G[:, [0, 4]] @ np.array([theta_dot, beta_dot]))
    x[6:9] = v
    return x


def make_rhs(params, alpha: float = ALPHA, with_forces: bool = False):
    """Return f(t, x, u) -> x' (and optionally lam) for model 2, x = [q (5), q' (5)]."""
    fG, fGd, _ = compiled()
    pv = params.vector()
    outline = params.outline
    rho = params.rho
    Mdiag = np.array([params.frame_inertia, params.ball_mass, params.ball_mass, params.ball_inertia, 0.0])
    K = np.zeros((8, 8))
    K[:5, :5] = np.diag(Mdiag)
    rhs_vec = np.zeros(8)
    m, g, c = params.ball_mass, params.gravity, params.frame_damping

    def rhs(t, x, u):
        G = np.array(fG(*x, *pv)).reshape(3, 5)
        Gd = np.array(fGd(*x, *pv))
        qd = x[5:]
        th, xb, zb, phi, be = x[:5]
        phi_res = _residual(th, xb, zb, phi, be, outline.centre_path_arc_length(be))
        K[:5, 5:] = -G.T
        K[5:, :5] = G
        rhs_vec[:5] = (u - c * qd[0], 0.0, -m * g, 0.0, 0.0)
        rhs_vec[5:] = -Gd - 2.0 * alpha * (G @ qd) - alpha * alpha * phi_res
        sol = np.linalg.solve(K, rhs_vec)
        xdot = np.concatenate([qd, sol[:5]])
        if with_forces:
            return xdot, sol[5:].copy()
        return xdot

    _, _, fP = compiled()

    def _residual(th, xb, zb, phi, be, s_p):
        Px, Pz, _, _ = fP(th, be, *pv)
        return np.array([xb - Px, zb - Pz, rho * (phi - th) - s_p])

    return rhs


def contact_forces(params, x, lam):
    """(normal, tangential) in-plane contact force of the plates on the ball, N."""
    _, _, fP = compiled()
    _, _, nx, nz = fP(x[0], x[4], *params.vector())
    F = lam[:2]
    return F[0] * nx + F[1] * nz, F[0] * nz - F[1] * nx
