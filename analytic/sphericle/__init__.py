"""Analytic models of the Sphericle (Bicchi et al.): a spherical shell rolling on
the floor, driven by an inner differential-drive cart.

Modules
-------
params       : :class:`Params`, read from the compiled MJCF (single source of numbers).
rotations    : elementary rotations, quaternions, the (u, v, psi) chart of eq. 1.
kinematics   : kinematic model (eq. 3) with global orientation integration.
derivation   : symbolic dynamics, two routes (Kane in rotation-matrix form;
               Lagrange in generalized coordinates + null-space projection).
dynamics     : fast numeric right-hand side, energy, zero-order-hold simulation.
linear       : linearization at rest, controllability, longitudinal model (eq. 18).
paper        : the formulas as printed in the paper (for the errata table).
"""
from .params import Params

__all__ = ["Params"]
