"""Physical parameters of the Sphericle (a frozen dataclass; pure data).

The numbers come from the compiled MJCF, the single source of physical
parameters: ``crossval.systems.sphericle.model`` reads and validates them.
Nothing here has a default value.  Sketch (side view, cart at rest at the bottom)::

            .-''''-.
          /    o    \\      o : shell centre (ball joint "cart_ball")
         |     |     |     | : rho - h (cart COM below the centre)
         |   [=*=]   |     * : cart COM, [=] cart, wheels on the inner surface
          \\  (o o)  /
            '-....-'
        ------+-------- floor (contact point, x, y)

Frames: cart x forward, y wheel axle, z radial towards the shell centre.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

#: the derivation's parameter symbols, in order (:mod:`.derivation`); keys of
#: :meth:`Params.symbol_values`.  Here, not in the derivation, so that the numeric
#: side reads the order without importing sympy.
PARAM_NAMES = ("rho", "M_s", "I_s", "M_u", "l", "I_ux", "I_uy", "I_uz", "g")


@dataclass(frozen=True)
class Params:
    """Sphericle parameters (SI units).

    Attributes
    ----------
    shell_radius : float
        rho [m].
    shell_mass : float
        M_s [kg].
    shell_inertia : float
        I_s [kg m^2], isotropic (thin shell ~ 2/3 M_s rho^2).
    cart_mass : float
        M_u [kg].
    com_offset : float
        h [m], distance of the cart COM from the shell surface along the radius
        (the COM is rho - h below the shell centre when the cart is at rest).
    cart_inertia : tuple of float
        (I_ux, I_uy, I_uz) [kg m^2] about the cart COM, cart axes.
    gravity : float
        g [m/s^2].
    input_map : tuple of tuple of float
        (2, 2); generalized forces on (nu_3, nu_4) = input_map @ (u_f [N], u_tau [N m])
        (the lower block of the paper's F-bar; from the actuator gears) [m, 1].
    side_slip_damping : float
        kv [N m s/rad] of the MJCF's no-side-slip device (the analytic model treats
        w_ux = 0 as an ideal constraint; kept for reporting).
    wheel_radius, wheel_track : float
        r_w, b [m] (decoration; wheel-torque mapping only; NaN when the MJCF has no wheels).
    """

    shell_radius: float
    shell_mass: float
    shell_inertia: float
    cart_mass: float
    com_offset: float
    cart_inertia: tuple[float, float, float]
    gravity: float
    input_map: tuple[tuple[float, float], tuple[float, float]]
    side_slip_damping: float
    wheel_radius: float
    wheel_track: float

    @property
    def pendulum_length(self) -> float:
        """l = rho - h [m], distance from the shell centre to the cart COM."""
        return self.shell_radius - self.com_offset

    @property
    def input_matrix(self) -> np.ndarray:
        """F-bar (4 x 2): generalized forces on nu = [w_sx, w_sy, w_uy, w_uz] per (u_f, u_tau)."""
        f = np.zeros((4, 2))
        f[2:, :] = np.asarray(self.input_map)
        return f

    def replace(self, **kw) -> "Params":
        """A copy with some fields changed (used for the paper's assumptions)."""
        return dataclasses.replace(self, **kw)

    def symbol_values(self) -> dict[str, float]:
        """Values keyed by the names used in :mod:`.derivation`."""
        ix, iy, iz = self.cart_inertia
        return dict(rho=self.shell_radius, M_s=self.shell_mass, I_s=self.shell_inertia,
                    M_u=self.cart_mass, l=self.pendulum_length, I_ux=ix, I_uy=iy, I_uz=iz,
                    g=self.gravity)
