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

Integration under the zero-order-hold input (:func:`simulate`), two backends:

``"compiled"`` (default)
    the numba right-hand side generated from the derivation (:mod:`.compiled`)
    through the compiled held-input loop of :mod:`analytic.held`;
``"scipy"``
    the Python right-hand side :func:`make_rhs` through the held-input loop of
    :func:`analytic.zoh.integrate_held` (scipy's DOP853), renormalizing the
    quaternions at every boundary.

Both restart the integrator at every hold instant with the same settings; they
agree to the integrator's tolerance (the tests bound the difference).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from analytic.zoh import Adaptive, integrate_held

from .params import PARAM_NAMES, Params
from .rotations import quat_rate_world, quat_to_mat, quats_to_mats

STATE_SIZE = 14
#: the quaternions' slices of the state: shell, cart
QUATERNIONS = (slice(2, 6), slice(6, 10))
BACKENDS = ("compiled", "scipy")
DEFAULT_BACKEND = "compiled"

#: the reference integrator: DOP853 (Hairer's 8(5,3) pair), restarted at every period boundary
REFERENCE = Adaptive("dop853 rtol 1e-10", "dop853", rtol=1e-10, atol=1e-12)


def param_tuple(params: Params) -> tuple[float, ...]:
    """The parameter values in :data:`.derivation.PARAM_NAMES` order (SI units)."""
    v = params.symbol_values()
    return tuple(v[k] for k in PARAM_NAMES)


def rest_state(x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    """Shell at rest at (x, y) [m], cart hanging at the bottom heading ``yaw`` [rad]."""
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
    from .derivation import kane_fused, kane_fused_printed_n     # sympy: the scipy backend only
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
    """Total energy T + V [J], V = M_u g z_COM with z = 0 at the shell centre (from the
    derivation's symbolic energy, :func:`.derivation.kane_functions`)."""
    from .derivation import kane_functions
    e = kane_functions()["energy"]
    r = quat_to_mat(state[6:10])
    return float(e(r.ravel(), state[10:14], param_tuple(params)))


def energy_series(states: np.ndarray, params: Params) -> np.ndarray:
    """T + V [J] of each row of ``states`` (n, 14), from the bodies' velocities (numpy).

    The same quantity as :func:`energy` by another route (no sympy): T = 1/2 M_s |v_s|^2
    + 1/2 I_s |w_s|^2 + 1/2 M_u |v_u|^2 + 1/2 w_u^T R_u I_u R_u^T w_u with v_s = rho
    [nu_2, -nu_1, 0], w_s = [nu_1, nu_2, 0], w_u = w_s + nu_3 e2 + nu_4 e3,
    v_u = v_s + w_u x (-l e3); V = -M_u g l e3_z.
    """
    s = np.atleast_2d(np.asarray(states, float))
    r = quats_to_mats(s[:, 6:10])
    nu = s[:, 10:14]
    rho, l = params.shell_radius, params.pendulum_length
    zero = np.zeros(len(s))
    w_s = np.column_stack([nu[:, 0], nu[:, 1], zero])
    v_s = rho * np.column_stack([nu[:, 1], -nu[:, 0], zero])
    w_u = w_s + nu[:, 2:3] * r[:, :, 1] + nu[:, 3:4] * r[:, :, 2]
    v_u = v_s + np.cross(w_u, -l * r[:, :, 2])
    w_body = np.einsum("nji,nj->ni", r, w_u)
    kin = 0.5 * (params.shell_mass * np.sum(v_s ** 2, 1) + params.shell_inertia * np.sum(w_s ** 2, 1)
                 + params.cart_mass * np.sum(v_u ** 2, 1) + w_body ** 2 @ np.asarray(params.cart_inertia))
    return kin - params.cart_mass * params.gravity * l * r[:, 2, 2]


def normalize_quaternions(state: np.ndarray) -> np.ndarray:
    """The state with both orientation quaternions scaled to unit norm."""
    s = np.array(state, float)
    s[2:6] /= np.linalg.norm(s[2:6])
    s[6:10] /= np.linalg.norm(s[6:10])
    return s


def simulate(params: Params, state0: np.ndarray, inputs, period: float, n: int | None = None,
             printed_n: bool = False, stepper=REFERENCE, backend: str = DEFAULT_BACKEND):
    """Integrate with the input held over each period (the project's zero-order hold).

    Parameters
    ----------
    params : Params
    state0 : ndarray, shape (14,)
    inputs : ndarray of shape (n, 2), or callable
        Held values ``[u_f (N), u_tau (N m)]`` per period, or a law ``law(k, t, x) -> u``
        evaluated at the start of each period.
    period : float
        Hold period [s].
    n : int, optional
        Number of periods (default ``len(inputs)``; required for a law).
    printed_n : bool
        Integrate the deliberately wrong model with the print's N (no nu_j^2 terms).
    stepper : analytic.zoh.Adaptive or FixedRK4
        The integrator settings (both backends).
    backend : {"compiled", "scipy"}
        See the module docstring.

    Returns
    -------
    states : ndarray, shape (n + 1, 14)
        At ``t_k = k period``; unit quaternions.
    inputs : ndarray, shape (n, 2)
    meta : dict
        ``wall_s``, ``nfev``, ``integrator``, ``backend``.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if callable(inputs):
        law: Callable = inputs
        if n is None:
            raise ValueError("simulate needs n (the number of periods) with an input law")
    else:
        held = np.asarray(inputs, float).reshape(-1, 2)
        n = len(held) if n is None else n
        if n > len(held):
            raise ValueError(f"{n} periods need {n} held inputs, got {len(held)}")
        law = lambda k, t, x: held[k]        # noqa: E731
    if backend == "compiled":
        from .compiled import dynamic_rhs, held_run, parameter_vector
        return held_run(dynamic_rhs(printed_n), parameter_vector(params), state0,
                        law if callable(inputs) else held, period, n, stepper, QUATERNIONS)
    states, held, meta = integrate_held(make_rhs(params, printed_n), state0, period, n, law, stepper,
                                        after_period=normalize_quaternions)
    return states, held, {**meta, "backend": "scipy"}
