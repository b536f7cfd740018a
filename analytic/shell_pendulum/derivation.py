"""Symbolic Euler-Lagrange derivation of the six formulations (sympy).

For each formulation the equations of motion are derived from

* the kinetic energy ``T`` and potential energy ``V`` of shell and pendulum,
* the Rayleigh dissipation function
  ``F = 1/2 c1 theta_b'^2 + 1/2 c2 (theta_p' - theta_b')^2``
  (c1: viscous torque on the shell's absolute rotation, against the ground;
  c2: viscous torque in the pendulum joint),
* the motor's virtual power ``tau (theta_p' - theta_b')``,

by ``d/dt dL/dq' - dL/dq + dF/dq' = Q``, and arranged in the paper's
configuration-space form (eq. 5)::

    A(q) q'' + B(q) [q1'^2, q2'^2] + C(q) q1' q2' + D q' + G(q) = Q(tau)

Two routes give ``T`` and ``V``:

``"physical"``
    written once in the observables (theta_b, theta_p) and mapped into each
    formulation's coordinates by ``S`` (see :mod:`.formulations`);
``"printed"``
    the energies as the paper prints them for each formulation
    (:mod:`.handbook`).

:func:`energy_route_mismatch` checks numerically that both routes give the
same energies; :func:`compare_with_handbook` compares every derived entry with
the printed one.  The symbolic work is small (two angles), but following the
project rule it is compared numerically at seeded random states, not by
``simplify``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from .formulations import FORMULATIONS, Formulation
from .handbook import ENTRY_NAMES, HANDBOOK

# Symbols -------------------------------------------------------------------
M1, M2, R, e, J1, J2, c1, c2, g, tau = sp.symbols("M1 M2 R e J1 J2 c1 c2 g tau", real=True)
th1, th2, dth1, dth2, ddth1, ddth2 = sp.symbols("th1 th2 dth1 dth2 ddth1 ddth2", real=True)
PARAM_SYMBOLS = (M1, M2, R, e, J1, J2, c1, c2, g)
q = sp.Matrix([th1, th2])
dq = sp.Matrix([dth1, dth2])
ddq = sp.Matrix([ddth1, ddth2])
_NAMESPACE = {s.name: s for s in (*PARAM_SYMBOLS, tau, th1, th2, dth1, dth2)}


def physical_energies(form: Formulation) -> tuple[sp.Expr, sp.Expr]:
    """T and V written in the observables and mapped into ``form``'s coordinates."""
    S = sp.Matrix(form.to_observables)
    theta_b, theta_p = S * q
    dtheta_b, dtheta_p = S * dq
    xdot = -R * dtheta_b                       # rolling without slip, x = x0 - R theta_b
    vpx = xdot + e * dtheta_p * sp.cos(theta_p)
    vpz = e * dtheta_p * sp.sin(theta_p)
    T = (sp.Rational(1, 2) * M1 * xdot**2 + sp.Rational(1, 2) * J1 * dtheta_b**2
         + sp.Rational(1, 2) * M2 * (vpx**2 + vpz**2) + sp.Rational(1, 2) * J2 * dtheta_p**2)
    V = -M2 * g * e * sp.cos(theta_p)
    return T, V


def printed_energies(form: Formulation) -> tuple[sp.Expr, sp.Expr]:
    """T = T1 + T2 and V = V2 as printed in the paper for ``form``."""
    book = HANDBOOK[form.name]
    T = sp.sympify(book["T1"], locals=_NAMESPACE) + sp.sympify(book["T2"], locals=_NAMESPACE)
    V = sp.sympify(book["V2"], locals=_NAMESPACE)
    return T, V


def dissipation_and_power(form: Formulation, excess: bool = False) -> tuple[sp.Expr, sp.Matrix]:
    """Rayleigh function F and generalized forces Q (motor, optionally + excess reaction)."""
    S = sp.Matrix(form.to_observables)
    dtheta_b, dtheta_p = S * dq
    F = sp.Rational(1, 2) * c1 * dtheta_b**2 + sp.Rational(1, 2) * c2 * (dtheta_p - dtheta_b)**2
    power = tau * (dtheta_p - dtheta_b)
    if excess:
        power += -tau * dtheta_b               # the reaction torque on the shell, a second time
    Q = sp.Matrix([sp.diff(power, v) for v in dq])
    return F, Q


@dataclass(frozen=True)
class Derivation:
    """Equations of motion of one formulation, in the paper's arrangement.

    Attributes
    ----------
    mass_matrix : sympy.Matrix (2, 2)        ``A(q)``  [kg m^2]
    centrifugal : sympy.Matrix (2, 2)        ``B(q)``, multiplies [q1'^2, q2'^2]
    coriolis : sympy.Matrix (2, 1)           ``C(q)``, multiplies q1' q2'
    damping : sympy.Matrix (2, 2)            ``D``     [N m s/rad]
    gravity : sympy.Matrix (2, 1)            ``G(q)``  [N m]
    input_forces : sympy.Matrix (2, 1)       ``Q(tau)`` [N m]
    """

    formulation: str
    route: str
    excess: bool
    T: sp.Expr
    V: sp.Expr
    mass_matrix: sp.Matrix
    centrifugal: sp.Matrix
    coriolis: sp.Matrix
    damping: sp.Matrix
    gravity: sp.Matrix
    input_forces: sp.Matrix

    @property
    def forcing(self) -> sp.Matrix:
        """Right-hand side f with ``mass_matrix * q'' = forcing`` (sympy.physics.mechanics style)."""
        vel = sp.Matrix([dth1**2, dth2**2])
        return (self.input_forces - self.centrifugal * vel - self.coriolis * dth1 * dth2
                - self.damping * dq - self.gravity)

    def entries(self) -> dict[str, sp.Expr]:
        """The eq.-5 entries by the paper's names (A11 ... Q2)."""
        out = {}
        for i in range(2):
            for j in range(2):
                out[f"A{i+1}{j+1}"] = self.mass_matrix[i, j]
                out[f"B{i+1}{j+1}"] = self.centrifugal[i, j]
                out[f"D{i+1}{j+1}"] = self.damping[i, j]
            out[f"C{i+1}1"] = self.coriolis[i]
            out[f"G{i+1}"] = self.gravity[i]
            out[f"Q{i+1}"] = self.input_forces[i]
        return out


def _lagrange(T: sp.Expr, V: sp.Expr, F: sp.Expr) -> sp.Matrix:
    """Left-hand side of the Euler-Lagrange equations, with q'' as symbols."""
    L = T - V
    rows = []
    for i in range(2):
        p_i = sp.diff(L, dq[i])
        ddt = sum(sp.diff(p_i, q[j]) * dq[j] + sp.diff(p_i, dq[j]) * ddq[j] for j in range(2))
        rows.append(ddt - sp.diff(L, q[i]) + sp.diff(F, dq[i]))
    return sp.Matrix(rows)


def _pythagoras(expr: sp.Expr) -> sp.Expr:
    """Replace sin(a)^2 by 1 - cos(a)^2 and expand: cheap, exact, and enough to show
    the entries in the paper's form (``trigsimp`` costs ~0.5 s per formulation)."""
    expr = sp.expand(expr)
    for f in expr.atoms(sp.sin):
        expr = sp.expand(expr.subs(f**2, 1 - sp.cos(f.args[0])**2))
    return sp.factor_terms(expr)


@cache
def derive(name: str, route: str = "physical", excess: bool = False) -> Derivation:
    """Derive formulation ``name`` ("A" ... "F") by ``route`` ("physical" or "printed")."""
    form = FORMULATIONS[name]
    T, V = physical_energies(form) if route == "physical" else printed_energies(form)
    F, Q = dissipation_and_power(form, excess)
    lhs = sp.expand(_lagrange(T, V, F))
    A = lhs.jacobian(ddq)
    rest = sp.expand(lhs - A * ddq)
    D = rest.jacobian(dq).subs({dth1: 0, dth2: 0})
    G = rest.subs({dth1: 0, dth2: 0})
    quad = sp.expand(rest - D * dq - G)
    B = sp.zeros(2, 2)
    C = sp.zeros(2, 1)
    for i in range(2):
        poly = sp.Poly(quad[i], dth1, dth2)
        B[i, 0] = poly.coeff_monomial(dth1**2)
        B[i, 1] = poly.coeff_monomial(dth2**2)
        C[i] = poly.coeff_monomial(dth1 * dth2)
        left = sp.expand(quad[i] - B[i, 0] * dth1**2 - B[i, 1] * dth2**2 - C[i] * dth1 * dth2)
        if left != 0:  # pragma: no cover - would mean terms beyond eq. 5's form
            raise AssertionError(f"formulation {name}: velocity terms outside eq. 5: {left}")
    tidy = _pythagoras
    return Derivation(name, route, excess, T, V, A.applyfunc(tidy), B.applyfunc(tidy),
                      C.applyfunc(tidy), D, G.applyfunc(tidy), Q)


def random_states(n: int, seed: int = 20260101) -> list[dict[sp.Symbol, float]]:
    """Seeded random substitution points: parameters in physical ranges, any angles/rates."""
    rng = np.random.default_rng(seed)
    pts = []
    for _ in range(n):
        pts.append({
            M1: rng.uniform(0.5, 10), M2: rng.uniform(0.2, 5), R: rng.uniform(0.05, 1),
            e: rng.uniform(0.01, 0.5), J1: rng.uniform(0.001, 1), J2: rng.uniform(0.0005, 0.5),
            c1: rng.uniform(0, 1), c2: rng.uniform(0, 1), g: rng.uniform(1, 20),
            tau: rng.uniform(-2, 2),
            th1: rng.uniform(-7, 7), th2: rng.uniform(-7, 7),
            dth1: rng.uniform(-10, 10), dth2: rng.uniform(-10, 10),
        })
    return pts


def _max_rel_diff(a: sp.Expr, b: sp.Expr, points) -> float:
    fa = sp.lambdify(list(points[0]), a, "math")
    fb = sp.lambdify(list(points[0]), b, "math")
    worst = 0.0
    for p in points:
        va, vb = fa(*p.values()), fb(*p.values())
        worst = max(worst, abs(va - vb) / max(1.0, abs(va), abs(vb)))
    return worst


def energy_route_mismatch(name: str, n: int = 25) -> dict[str, float]:
    """Largest relative difference of T and V between the two routes at random states."""
    form = FORMULATIONS[name]
    Tp, Vp = physical_energies(form)
    Tb, Vb = printed_energies(form)
    pts = random_states(n)
    return {"T": _max_rel_diff(Tp, Tb, pts), "V": _max_rel_diff(Vp + 0, Vb, pts)}


@dataclass(frozen=True)
class EntryComparison:
    formulation: str
    entry: str
    printed: str
    derived: str
    max_rel_diff: float

    @property
    def agrees(self) -> bool:
        return self.max_rel_diff < 1e-12


def compare_with_handbook(name: str, n: int = 25) -> list[EntryComparison]:
    """Every eq.-5 entry of the derivation against the transcribed handbook entry."""
    book = HANDBOOK[name]
    derived = derive(name).entries()
    pts = random_states(n)
    printed = [sp.sympify(book.get(entry, "0"), locals=_NAMESPACE) for entry in ENTRY_NAMES]
    mine = [derived[entry] for entry in ENTRY_NAMES]
    args = list(pts[0])
    f_printed = sp.lambdify(args, printed, "math")
    f_mine = sp.lambdify(args, mine, "math")
    worst = np.zeros(len(ENTRY_NAMES))
    for p in pts:
        a = np.array(f_mine(*p.values()), float)
        b = np.array(f_printed(*p.values()), float)
        worst = np.maximum(worst, np.abs(a - b) / np.maximum(1.0, np.maximum(np.abs(a), np.abs(b))))
    return [EntryComparison(name, entry, str(pr), str(d), float(w))
            for entry, pr, d, w in zip(ENTRY_NAMES, printed, mine, worst)]
