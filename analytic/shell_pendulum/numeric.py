"""Fast numeric right-hand sides generated from the symbolic derivation.

``sympy.lambdify`` (math module, common-subexpression elimination) turns each
formulation's ``q'' = A(q)^-1 (Q - B v - C q1'q2' - D q' - G)`` into a plain
Python function of floats; no sympy object is touched while integrating.
The 2x2 solve is written out by Cramer's rule inside the generated code.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING, Callable

import numpy as np

from .formulations import FORMULATIONS, Formulation
from .params import ShellPendulumParams

if TYPE_CHECKING:
    import sympy as sp

# sympy and the derivation are imported inside the functions that use them: a
# NumericModel run by the compiled backend (warm disk cache) never needs them.


@cache
def input_symbols():
    """``(Q1, Q2, t, tau, k1, k2)``: generalized forces, time, motor torque, torque map (sympy)."""
    import sympy as sp
    return (*sp.symbols("Q1 Q2", real=True), *sp.symbols("t tau k1 k2", real=True))


@cache
def _acceleration_exprs(name: str) -> tuple[sp.Expr, sp.Expr]:
    import sympy as sp

    from .derivation import derive, dq, dth1, dth2
    d = derive(name)
    _Q1, _Q2 = input_symbols()[:2]
    vel = sp.Matrix([dth1**2, dth2**2])
    f = (sp.Matrix([_Q1, _Q2]) - d.centrifugal * vel - d.coriolis * dth1 * dth2
         - d.damping * dq - d.gravity)
    A = d.mass_matrix
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    dd1 = (A[1, 1] * f[0] - A[0, 1] * f[1]) / det
    dd2 = (A[0, 0] * f[1] - A[1, 0] * f[0]) / det
    return dd1, dd2


@cache
def _acceleration_function(name: str) -> Callable[..., tuple[float, float]]:
    """``(q1, q2, q1', q2', Q1, Q2, *params) -> (q1'', q2'')`` as generated code."""
    import sympy as sp

    from .derivation import PARAM_SYMBOLS, dq, q
    _Q1, _Q2 = input_symbols()[:2]
    args = [q[0], q[1], dq[0], dq[1], _Q1, _Q2, *PARAM_SYMBOLS]
    return sp.lambdify(args, _acceleration_exprs(name), modules="math", cse=True)


@cache
def state_derivative_function(name: str) -> Callable[..., list[float]]:
    """``f(t, x, tau, k1, k2, M1, M2, R, e, J1, J2, c1, c2, g) -> x'`` as generated code.

    The signature is the one :class:`scipy.integrate.ode` calls with
    ``set_f_params(tau, k1, k2, *params)``, so no Python wrapper runs per
    evaluation; ``(k1, k2)`` is the formulation's motor-torque map.
    """
    import sympy as sp

    from .derivation import PARAM_SYMBOLS, dq, q
    _Q1, _Q2, _t, _tau, _k1, _k2 = input_symbols()
    acc = _acceleration_exprs(name)
    Q = {_Q1: _k1 * _tau, _Q2: _k2 * _tau}
    exprs = [dq[0], dq[1], acc[0].subs(Q), acc[1].subs(Q)]
    args = [_t, [q[0], q[1], dq[0], dq[1]], _tau, _k1, _k2, *PARAM_SYMBOLS]
    return sp.lambdify(args, exprs, modules="math", cse=True)


@dataclass(frozen=True)
class NumericModel:
    """One formulation (optionally with the excess reaction torque), ready to integrate.

    State ``x = [q1, q2, q1', q2']`` in the formulation's own coordinates.
    """

    formulation: Formulation
    excess: bool
    params: ShellPendulumParams

    @property
    def label(self) -> str:
        return "analytic_excess" if self.excess and self.formulation.name == "C" else (
            f"analytic_{self.formulation.name}" + ("_excess" if self.excess else ""))

    def torque_map(self) -> np.ndarray:
        f = self.formulation
        return f.excess_torque_map() if self.excess else f.motor_torque_map()

    def energy(self, x: np.ndarray) -> np.ndarray:
        """Total mechanical energy T + V [J] along states ``x`` (shape (n, 4))."""
        fn = _energy_function(self.formulation.name)
        p = self.params.as_tuple()
        x = np.atleast_2d(x)
        return np.array([fn(*row, *p) for row in x])


@cache
def _energy_function(name: str):
    import sympy as sp

    from .derivation import PARAM_SYMBOLS, derive, dq, q
    d = derive(name)
    return sp.lambdify([q[0], q[1], dq[0], dq[1], *PARAM_SYMBOLS], d.T + d.V, modules="math",
                       cse=True)


def numeric_model(name: str, params: ShellPendulumParams, excess: bool = False) -> NumericModel:
    return NumericModel(FORMULATIONS[name], excess, params)
