"""Kinematic model of the Sphericle (paper eqs. 1-3).

q = [x, y, u, v, psi, theta]; inputs u1 (forward speed of the cart, m/s) and u2
(turn rate, rad/s)::

    dq/dt = g1(q) u1 + g2(q) u2

    g1 = [cos th, sin th, cos(th+psi)/(rho cos v), -sin(th+psi)/rho,
          tan v cos(th+psi)/rho, 0],    g2 = [0, 0, 0, 0, 0, 1]

(derived from J_s^-1 w_s; the print's fourth entry carries an extra 1/cos v, which
violates the paper's own rolling constraint, see :mod:`.paper` and the errata).

The (u, v, psi) chart is singular at v = +-pi/2; :func:`integrate_global` carries
the shell orientation as a quaternion instead (dR_s/dt = w_s^ R_s with the rolling
angular velocity w_s = (u1/rho) [-sin th, cos th, 0]) and recovers (u, v, psi) with
:func:`~.rotations.shell_chart` afterwards.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .rotations import mat_to_quat, quat_rate_world, quat_to_mat, shell_chart, shell_rotation


def shell_jacobian(u: float, v: float, psi: float) -> np.ndarray:
    """J_s of eq. 2 as printed: w_s = J_s d/dt [u, v, psi]."""
    cv, sv, cp, sp_ = np.cos(v), np.sin(v), np.cos(psi), np.sin(psi)
    return np.array([[cv * sp_, cp, 0.0], [cv * cp, -sp_, 0.0], [sv, 0.0, -1.0]])


def input_fields(q: np.ndarray, rho: float) -> tuple[np.ndarray, np.ndarray]:
    """g1(q), g2(q) of eq. 3 (derived; differs from the print in entry 4)."""
    x, y, u, v, psi, th = q
    c = np.cos(th + psi)
    g1 = np.array([np.cos(th), np.sin(th), c / (rho * np.cos(v)),
                   -np.sin(th + psi) / rho, np.tan(v) * c / rho, 0.0])
    g2 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    return g1, g2


def constraint_matrix(q: np.ndarray, rho: float) -> np.ndarray:
    """Pfaffian constraints A_k(q) dq/dt = 0 of sec. 2 (4 x 6).

    rows: v_Px = dx - rho w_sy, v_Py = dy + rho w_sx, w_sz, and the heading
    constraint dy cos th - dx sin th (the cart's wheels).
    """
    x, y, u, v, psi, th = q
    js = shell_jacobian(u, v, psi)
    a = np.zeros((4, 6))
    a[0, 0], a[0, 2:5] = 1.0, -rho * js[1]
    a[1, 1], a[1, 2:5] = 1.0, rho * js[0]
    a[2, 2:5] = js[2]
    a[3, 0], a[3, 1] = -np.sin(th), np.cos(th)
    return a


def chart_rhs(t, q, u1, u2, rho):
    g1, g2 = input_fields(q, rho)
    return g1 * u1 + g2 * u2


def global_rhs(t, s, u1, u2, rho):
    """s = [x, y, theta, q_s (4)]."""
    th = s[2]
    w = (u1 / rho) * np.array([-np.sin(th), np.cos(th), 0.0])
    out = np.empty(7)
    out[0], out[1], out[2] = np.cos(th) * u1, np.sin(th) * u1, u2
    out[3:7] = quat_rate_world(s[3:7], w)
    return out


def integrate_global(q0: np.ndarray, u1: np.ndarray, u2: np.ndarray, period: float, rho: float,
                     rtol: float = 1e-10, atol: float = 1e-12) -> dict:
    """Integrate eq. 3 in global form with inputs held over each period.

    Parameters
    ----------
    q0 : [x, y, u, v, psi, theta] initial configuration (chart used only here)
    u1, u2 : (n,) held inputs [m/s], [rad/s]
    Returns
    -------
    dict with ``time`` (n+1), ``xy`` (n+1, 2), ``theta``, ``R_s`` (n+1, 3, 3), ``chart``
    (n+1, 3) = recovered (u, v, psi).
    """
    s = np.concatenate([q0[:2], [q0[5]], mat_to_quat(shell_rotation(*q0[2:5]))])
    n = len(u1)
    out = np.empty((n + 1, 7))
    out[0] = s
    for k in range(n):
        sol = solve_ivp(global_rhs, (k * period, (k + 1) * period), s, method="DOP853",
                        args=(float(u1[k]), float(u2[k]), rho), rtol=rtol, atol=atol)
        s = sol.y[:, -1].copy()
        s[3:7] /= np.linalg.norm(s[3:7])
        out[k + 1] = s
    rs = np.array([quat_to_mat(qq) for qq in out[:, 3:7]])
    return dict(time=np.arange(n + 1) * period, xy=out[:, :2], theta=out[:, 2], R_s=rs,
                chart=np.array([shell_chart(r) for r in rs]), quat=out[:, 3:7])


def integrate_chart(q0: np.ndarray, u1: float, u2: float, t_end: float, rho: float) -> np.ndarray:
    """Integrate eq. 3 in the (u, v, psi) chart (constant inputs); fails near v = +-pi/2."""
    sol = solve_ivp(chart_rhs, (0.0, t_end), q0, method="DOP853", args=(u1, u2, rho),
                    rtol=1e-10, atol=1e-12)
    return sol.y[:, -1]


def integrate_chart_held(q0: np.ndarray, u1: np.ndarray, u2: np.ndarray, period: float, rho: float,
                         rtol: float = 1e-10, atol: float = 1e-12) -> np.ndarray:
    """Eq. 3 in the (u, v, psi) chart (g1, g2 of :func:`input_fields`) with inputs held
    over each period; returns q at the period boundaries, (n+1, 6). Only valid away
    from v = +-pi/2 (the second route to :func:`integrate_global`)."""
    q = np.asarray(q0, float).copy()
    out = np.empty((len(u1) + 1, 6))
    out[0] = q
    for k in range(len(u1)):
        sol = solve_ivp(chart_rhs, (k * period, (k + 1) * period), q, method="DOP853",
                        args=(float(u1[k]), float(u2[k]), rho), rtol=rtol, atol=atol)
        q = sol.y[:, -1]
        out[k + 1] = q
    return out
