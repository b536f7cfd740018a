"""The symbol bookkeeping behind :class:`analytic.mechanics.MechanicsModel`.

:class:`Symbols` replaces the dynamic symbols of a ``sympy.physics.mechanics``
derivation (coordinates, speeds, their time derivatives, inputs and input
rates) by plain ones and fixes the argument layout of every generated
function (:mod:`.mechanics_code`); :func:`kane_constraints` reads Kane's
velocity constraints.  Nothing is solved or simplified symbolically.
"""
from __future__ import annotations


import sympy as sp
from sympy.physics import mechanics as me

INPUT_RATE_MODES = (None, "held", "supplied")


def symbol_name(s) -> str:
    return s.func.__name__ if isinstance(s, sp.core.function.AppliedUndef) else str(s)


def kane_constraints(kane, dep, given, kdmap) -> sp.Matrix:
    """Velocity constraint residuals (m x 1), linear in the speeds."""
    if given is not None:
        cons = me.msubs(sp.Matrix(list(given)), kdmap)
    elif dep:
        k_nh, f_nh = getattr(kane, "_k_nh", None), getattr(kane, "_f_nh", None)
        if k_nh is None or f_nh is None:
            raise ValueError("cannot read kane's velocity constraints: pass velocity_constraints")
        cons = k_nh * kane.u + f_nh
    else:
        cons = sp.zeros(0, 1)
    if cons.shape[0] != len(dep):
        raise ValueError(f"{cons.shape[0]} velocity constraints for {len(dep)} dependent speeds")
    return cons


class Symbols:
    """Replacement of dynamic symbols by plain ones, and the argument layout.

    Numeric argument order of every compiled function:
    ``(t, *q, *speeds, *dq/dt, *inputs, [*input rates], *params)``, where the
    state supplies ``q`` and the leading speeds (or dq/dt for Lagrange).
    """

    def __init__(self, q, speeds, qdots, inputs, params, t, input_rates):
        if input_rates not in INPUT_RATE_MODES:
            raise ValueError(f"input_rates must be one of {INPUT_RATE_MODES}")
        self.t, self.params, self.rates_mode = t, list(params), input_rates
        self.inputs = list(inputs)
        dyn = list(q) + list(speeds) + self.inputs
        self.fn_map = {s: sp.Dummy(symbol_name(s)) for s in dyn}
        self.qd_map = {d: sp.Dummy(f"d{symbol_name(s)}") for s, d in zip(q, qdots)}
        self.rate_map = {sp.Derivative(s, t): sp.Dummy(f"d{symbol_name(s)}") for s in self.inputs}
        self.arg_list = ([t] + [self.fn_map[s] for s in list(q) + list(speeds)]
                         + list(self.qd_map.values()) + [self.fn_map[s] for s in self.inputs]
                         + (list(self.rate_map.values()) if input_rates == "supplied" else [])
                         + self.params)
        names = [symbol_name(s) for s in self.inputs]
        if input_rates == "supplied":
            names += [f"d{n}/dt" for n in names]
        self.input_names = tuple(names)

    def convert(self, expr: sp.Matrix) -> sp.Matrix:
        """Plain-symbol form of ``expr``; unknown symbols or derivatives raise."""
        expr = sp.Matrix(expr)
        rates = {d for d in expr.atoms(sp.Derivative) if d.expr in self.inputs}
        if rates and self.rates_mode is None:
            raise ValueError(f"the equations contain input rates {sorted(map(str, rates))}: "
                             "choose input_rates='held' or 'supplied'")
        if self.rates_mode == "held":
            expr = expr.xreplace(dict.fromkeys(rates, 0))
        elif any(d not in self.rate_map for d in rates):
            raise ValueError("only first time derivatives of inputs can be supplied")
        expr = expr.xreplace({**self.qd_map, **self.rate_map}).xreplace(self.fn_map)
        left = expr.atoms(sp.Derivative) | expr.atoms(sp.core.function.AppliedUndef)
        unknown = (expr.free_symbols - set(self.arg_list)) | left
        if unknown:
            raise ValueError(f"symbols not declared as q, u, inputs or params: "
                             f"{sorted(map(str, unknown))}")
        return expr
