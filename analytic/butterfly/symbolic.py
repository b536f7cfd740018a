"""Symbolic kinematics of the butterfly robot (sympy), shared by model 1 and model 2.

Symbols: frame angle ``th`` (about +y), outline angle ``be`` of the contact point,
parameters ``a, b`` (outline), ``rho`` (effective rolling radius), ``m`` (ball mass),
``Jb`` (ball inertia), ``Jf`` (frame inertia), ``g``, ``c`` (hinge damping).
World coordinates are (x, z); the frame rotation R(th) maps frame [x, z] to world::

    R(th) = [[ cos th, sin th],
             [-sin th, cos th]]        (rotation about +y)
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

th, be = sp.symbols("theta beta", real=True)
thd, bed = sp.symbols("theta_dot beta_dot", real=True)
thdd, bedd = sp.symbols("theta_ddot beta_ddot", real=True)
a, b, rho, m, Jb, Jf, g, c = sp.symbols("a b rho m J_b J_f g c", positive=True)
PARAMS = (a, b, rho, m, Jb, Jf, g, c)


def rotation(angle):
    return sp.Matrix([[sp.cos(angle), sp.sin(angle)], [-sp.sin(angle), sp.cos(angle)]])


@lru_cache(maxsize=None)
def kinematics():
    """Return a dict of sympy expressions: delta, normal n, centre path p (frame),
    world ball centre P, arc-length rates of outline and centre path, normal angle rate."""
    delta = a - b * sp.cos(2 * be)
    d1 = sp.diff(delta, be)
    d2 = sp.diff(d1, be)
    e_r = sp.Matrix([sp.sin(be), sp.cos(be)])
    e_b = sp.Matrix([sp.cos(be), -sp.sin(be)])
    speed_c = sp.sqrt(delta**2 + d1**2)
    n = (delta * e_r - d1 * e_b) / speed_c
    p = delta * e_r + rho * n
    gamma_dot = (delta**2 + 2 * d1**2 - delta * d2) / (delta**2 + d1**2)
    speed_p = speed_c + rho * gamma_dot
    P = rotation(th) * p
    return dict(delta=delta, n=n, p=p, P=P, speed_c=speed_c, speed_p=speed_p, gamma_dot=gamma_dot,
                n_world=rotation(th) * n)
