"""Fast numeric dynamics of the Sphericle (route A of :mod:`.derivation`).

State (14), global orientation, no chart singularity::

    X = [x, y,  q_s (4),  q_u (4),  nu (4)]
         |      |         |         nu = [w_sx, w_sy, w_uy, w_uz]  [rad/s]
         |      |         cart orientation R_u, world frame (w, x, y, z)
         |      shell orientation R_s, world frame
         contact point on the floor [m]

Input u = [u_f (N, forward wheel force), u_tau (N m, turning torque)].

    dx/dt = rho nu_2,  dy/dt = -rho nu_1
    dq_s/dt = 1/2 [0, w_s] (x) q_s,   w_s = [nu_1, nu_2, 0]
    dq_u/dt = 1/2 [0, w_u] (x) q_u,   w_u = w_s + nu_3 e2 + nu_4 e3
    Mbar(R_u) dnu/dt = Fbar u - n1(R_u, nu) - n2(R_u)
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .derivation import PARAM_NAMES, kane_functions, kane_fused, kane_fused_printed_n
from .params import Params
from .rotations import quat_rate_world, quat_to_mat

STATE_SIZE = 14


def param_tuple(params: Params) -> tuple[float, ...]:
    v = params.symbol_values()
    return tuple(v[k] for k in PARAM_NAMES)


def rest_state(x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """Shell at rest, cart hanging at the bottom heading ``yaw`` [rad]."""
    s = np.zeros(STATE_SIZE)
    s[0], s[1] = x, y
    s[2] = 1.0
    s[6:10] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    return s


def make_rhs(params: Params, printed_n: bool = False):
    """Return ``f(t, X, u) -> dX/dt`` bound to ``params`` (no sympy inside).

    ``printed_n=True`` drops the nu_j^2 terms of n1, as the paper's N_i(j,j) = 0 claims
    (a deliberately wrong variant, used to show that the comparison detects it).
    """
    fused = kane_fused_printed_n() if printed_n else kane_fused()
    p = param_tuple(params)
    rho = params.shell_radius
    fbar = params.input_matrix

    def rhs(t, state, u):
        qs, qu, nu = state[2:6], state[6:10], state[10:14]
        r = quat_to_mat(qu)
        vals = fused(r.ravel().tolist(), nu.tolist(), p)
        mbar = np.array(vals[:16]).reshape(4, 4)
        nud = np.linalg.solve(mbar, fbar @ u - np.array(vals[16:]))
        w_s = np.array([nu[0], nu[1], 0.0])
        w_u = w_s + nu[2] * r[:, 1] + nu[3] * r[:, 2]
        out = np.empty(STATE_SIZE)
        out[0], out[1] = rho * nu[1], -rho * nu[0]
        out[2:6] = quat_rate_world(qs, w_s)
        out[6:10] = quat_rate_world(qu, w_u)
        out[10:14] = nud
        return out

    return rhs


def energy(state: np.ndarray, params: Params) -> float:
    """Total energy T + V [J], V = M_u g z_COM with z = 0 at the shell centre."""
    e = kane_functions()["energy"]
    r = quat_to_mat(state[6:10])
    return float(e(r.ravel(), state[10:14], param_tuple(params)))


@dataclass
class Trajectory:
    """Result of a simulation: samples at the control-period boundaries."""
    time: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    metadata: dict = field(default_factory=dict)


def simulate_zoh(params: Params, state0: np.ndarray, inputs: np.ndarray, period: float,
                 rtol: float = 1e-10, atol: float = 1e-12, printed_n: bool = False) -> Trajectory:
    """Integrate with inputs held over each control period (project ZOH protocol).

    ``inputs[k]`` is applied on [k T, (k+1) T); the integrator (DOP853) is restarted
    at every boundary and the quaternions renormalized there.
    """
    rhs = make_rhs(params, printed_n)
    n = len(inputs)
    states = np.empty((n + 1, STATE_SIZE))
    states[0] = state0
    s = np.array(state0, float)
    nfev = 0
    for k in range(n):
        u = np.asarray(inputs[k], float)
        sol = solve_ivp(rhs, (k * period, (k + 1) * period), s, method="DOP853", args=(u,),
                        rtol=rtol, atol=atol)
        if not sol.success:  # pragma: no cover
            raise RuntimeError(f"analytic integration failed at t={k * period}: {sol.message}")
        nfev += sol.nfev
        s = sol.y[:, -1].copy()
        s[2:6] /= np.linalg.norm(s[2:6])
        s[6:10] /= np.linalg.norm(s[6:10])
        states[k + 1] = s
    return Trajectory(np.arange(n + 1) * period, states, np.asarray(inputs, float),
                      dict(nfev=nfev, rtol=rtol, atol=atol, period=period))
