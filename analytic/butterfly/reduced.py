"""Model 1: reduced two-degree-of-freedom Lagrangian of the butterfly robot.

Generalised coordinates q = [theta, beta]: frame angle about the motor axis (+y)
and the outline angle of the contact point (see :mod:`.geometry`). State
x = [theta, beta, theta_dot, beta_dot]; input u = motor torque, N m.

Energies (ball centre P(theta, beta) = R(theta) p(beta), p = c + rho n)::

    T = 1/2 J_f theta'^2 + 1/2 m |P'|^2 + 1/2 J_b omega_b^2,
    omega_b = theta' + s_p'(beta) beta' / rho       (rolling: centre-path arc length)
    V = m g P_z

Euler-Lagrange with generalised forces Q = [u - c theta', 0] gives
M(q) q'' + h(q, q') = Q, derived with sympy (no simplify) and printed as
``lambdify(cse=True)`` prints it (scalar ``math`` code), kept on disk by :mod:`.generated` (plain
Python for :func:`make_rhs` and the outputs, numba for :func:`compiled_rhs`).

``variant="outline"`` replaces s_p' by the outline's |c'| in omega_b: the
rolling term of the other public MATLAB variant, kept only to show (against
MuJoCo) that it is wrong.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import generated

# sympy and :mod:`.symbolic` are imported by the derivation functions, which run on a cache
# miss only (:mod:`.generated`): a warm start computes with the cached code without them.

VARIANTS = ("centre", "outline")


@lru_cache(maxsize=None)
def derive(variant: str = "centre"):
    """Symbolic M (2x2), h (2,), kinetic and potential energy for a rolling-term variant."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}")
    import sympy as sp

    from . import symbolic as S
    k = S.kinematics()
    q = sp.Matrix([S.th, S.be])
    qd = sp.Matrix([S.thd, S.bed])
    qdd = sp.Matrix([S.thdd, S.bedd])
    Pd = k["P"].jacobian(q) * qd
    rate = k["speed_p"] if variant == "centre" else k["speed_c"]
    omega_b = S.thd + rate * S.bed / S.rho
    T = sp.Rational(1, 2) * (S.Jf * S.thd**2 + S.m * (Pd.T * Pd)[0] + S.Jb * omega_b**2)
    V = S.m * S.g * k["P"][1]
    L = T - V
    eqs = []
    for qi, qdi in zip(q, qd):
        dL_dqd = sp.diff(L, qdi)
        ddt = sum(sp.diff(dL_dqd, x) * xd for x, xd in zip(q, qd)) \
            + sum(sp.diff(dL_dqd, xd) * xdd for xd, xdd in zip(qd, qdd))
        eqs.append(ddt - sp.diff(L, qi))
    eqs = sp.Matrix(eqs)
    M = eqs.jacobian(qdd)
    h = eqs.subs({S.thdd: 0, S.bedd: 0})
    h = h + sp.Matrix([S.c * S.thd, 0])           # damping moved to the left-hand side
    return dict(M=M, h=h, T=T, V=V, omega_b=omega_b)


def output_exprs(variant: str = "centre"):
    """The sympy expressions behind :func:`compiled`: ``([M00, M01, M11, h0, h1], [P_x, P_z,
    omega_b, energy, a_x_conv, a_z_conv, J00, J01, J10, J11, n_x, n_z])``."""
    import sympy as sp

    from . import symbolic as S
    d = derive(variant)
    k = S.kinematics()
    M, h = d["M"], d["h"]
    q = sp.Matrix([S.th, S.be])
    qd = sp.Matrix([S.thd, S.bed])
    J = k["P"].jacobian(q)
    conv = (J * qd).jacobian(q) * qd
    return ([M[0, 0], M[0, 1], M[1, 1], h[0], h[1]],
            [k["P"][0], k["P"][1], d["omega_b"], d["T"] + d["V"], conv[0], conv[1],
             J[0, 0], J[0, 1], J[1, 0], J[1, 1], k["n_world"][0], k["n_world"][1]])


@lru_cache(maxsize=None)
def compiled(variant: str = "centre"):
    """Fast numeric functions (math-module code printed as ``lambdify(cse=True)`` prints
    :func:`output_exprs`, cached on disk by :mod:`.generated`: a warm start does not derive):

    ``mh(theta, beta, theta_dot, beta_dot, *params) -> (M00, M01, M11, h0, h1)``,
    ``out(...)`` -> (P_x, P_z, omega_b, energy, a_x_conv, a_z_conv, J00, J01, J10, J11, n_x, n_z)
    where the ball acceleration is a_P = J q'' + a_conv.
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}")
    ns = generated.python_module(f"model1_{variant}")
    return ns["mh"], ns["out"]


def compiled_rhs(variant: str = "centre"):
    """Numba ``rhs(t, x, u, p, out)`` of model 1 (x = [theta, beta, theta', beta'], u = [tau] N m,
    p = :func:`parameter_vector`), for :mod:`analytic.held`; from the disk cache."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}")
    return generated.compiled_rhs(f"model1_{variant}")


def parameter_vector(params) -> np.ndarray:
    """``p`` of :func:`compiled_rhs`: ``params.vector()`` as float64 (SI units)."""
    return generated.parameter_vector("model1_centre", params)


def make_rhs(params, variant: str = "centre"):
    """Return f(t, x, u) -> x_dot for model 1 with the given :class:`Params`."""
    mh, _ = compiled(variant)
    pv = params.vector()

    def rhs(t, x, u):
        m00, m01, m11, h0, h1 = mh(x[0], x[1], x[2], x[3], *pv)
        r0, r1 = u - h0, -h1
        det = m00 * m11 - m01 * m01
        return np.array([x[2], x[3], (m11 * r0 - m01 * r1) / det, (m00 * r1 - m01 * r0) / det])
    return rhs


def outputs(params, times, states, inputs, variant: str = "centre"):
    """Observables along a model-1 trajectory.

    Returns a dict of arrays: ``ball_xz`` (N, 2) world ball centre, m; ``spin`` ball
    angular velocity about +y, rad/s; ``energy`` T + V, J; ``normal_force`` and
    ``tangential_force`` (in-plane contact force of both plates on the ball,
    along the world outward normal and the tangent t), N; ``force_xz`` (N, 2) the same
    force as a world vector, N; ``normal_xz`` (N, 2) the world outward normal.
    """
    mh, out = compiled(variant)
    rhs = make_rhs(params, variant)
    pv = params.vector()
    n = len(times)
    res = {k: np.empty(n) for k in ("spin", "energy", "normal_force", "tangential_force")}
    for k in ("ball_xz", "force_xz", "normal_xz"):
        res[k] = np.empty((n, 2))
    m, g = params.ball_mass, params.gravity
    for i in range(n):
        x = states[i]
        Px, Pz, w, E, cx, cz, j00, j01, j10, j11, nx, nz = out(x[0], x[1], x[2], x[3], *pv)
        qdd = rhs(times[i], x, inputs[i])[2:]
        ax = j00 * qdd[0] + j01 * qdd[1] + cx
        az = j10 * qdd[0] + j11 * qdd[1] + cz
        Fx, Fz = m * ax, m * az + m * g              # force of the plates on the ball
        res["ball_xz"][i] = (Px, Pz)
        res["force_xz"][i] = (Fx, Fz)
        res["normal_xz"][i] = (nx, nz)
        res["spin"][i] = w
        res["energy"][i] = E
        res["normal_force"][i] = Fx * nx + Fz * nz
        res["tangential_force"][i] = Fx * nz - Fz * nx   # t = [cos gamma, -sin gamma] = [n_z, -n_x]
    return res


def rest_state(beta=0.0, theta=0.0):
    return np.array([theta, beta, 0.0, 0.0])

