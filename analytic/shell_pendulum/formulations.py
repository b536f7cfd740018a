"""The six unified forward-motion formulations A-F of Ylikorpi et al.

Physical convention used across the project (the *observables*)::

        z ^          viewed from the front: the observer stands at -y and
          |          looks along +y, so x points right and z up.  Positive
          |   .--.   rotation is counter-clockwise in this view, i.e. about
          |  /  | \\  the world axis -y (the MJCF hinges use axis="0 -1 0").
          | |   o  |  o : shell centre, height R above the floor
          |  \\  |e/   | : pendulum arm, COM at distance e from o
          |   '--'
     -----+-------------> x
              contact

    ball_position    x_c = x_0 - R * theta_b            [m]
    ball_angle       theta_b  shell absolute angle, ccw  [rad]
    pendulum_angle   theta_p  pendulum absolute angle, ccw from the
                              downward vertical          [rad]
    motor_angle      theta_p - theta_b (pendulum relative to shell) [rad]
    motor torque     tau: torque of the motor on the pendulum, ccw; the
                     shell receives the reaction -tau    [N m]

Each formulation picks its own generalized coordinates (q1, q2); all six are
linear in the observables, ``[theta_b, theta_p] = S @ [q1, q2]``.  The paper's
formulations are fixed only up to a mirror image (flipping every sign leaves
T, V and the matrices unchanged); we fix the mirror so that the pendulum
angle, where it is absolute, is counter-clockwise as in the paper's Fig. 1.

=====  ======================================  ==========================  ============
 form  q1, q2                                   S                           Q(tau)
=====  ======================================  ==========================  ============
  A    q1 = theta_b - theta_p (ball relative    ((1, 1), (0, 1))          (-tau, 0)
       to pendulum, = -motor angle),
       q2 = pendulum absolute
  B    q1 = ball absolute, *clockwise*;         ((-1, 0), (0, 1))          (tau, tau)
       q2 = pendulum absolute, ccw
  C    q1 = ball absolute, q2 = motor angle     ((1, 0), (1, 1))           (0, tau)
       (Fig. 1 of the paper)
  D    q1 = ball absolute, *clockwise*;         ((-1, 0), (-1, 1))         (0, tau)
       q2 = motor angle, ccw
  E    q1 = ball absolute, q2 = pendulum        ((1, 0), (0, 1))           (-tau, tau)
       absolute, both ccw
  F    q1 = motor angle, q2 = pendulum          ((-1, 1), (0, 1))          (tau, 0)
       absolute; ball = q2 - q1
=====  ======================================  ==========================  ============

The generalized forces follow from the motor's virtual power
``tau * (theta_p' - theta_b')`` projected on each q: ``Q = tau * (S[1] - S[0])``.
The *excess reaction torque* variant adds the reaction -tau on the shell a
second time: ``Q_excess = Q - tau * S[0]``.  For C that is the paper's third
curve, Q = (-tau, tau).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Formulation:
    """One of the six coordinate choices of the paper's Appendix 1.

    Attributes
    ----------
    name : str
        ``"A"`` ... ``"F"``.
    title : str
        The paper's heading.
    q1, q2 : str
        What the coordinates mean, with their positive sense.
    to_observables : tuple of tuple of int
        ``S`` with ``[theta_b, theta_p] = S @ [q1, q2]`` (see module docstring).
    """

    name: str
    title: str
    q1: str
    q2: str
    to_observables: tuple[tuple[int, int], tuple[int, int]]

    @property
    def S(self) -> np.ndarray:
        return np.array(self.to_observables, dtype=float)

    @property
    def S_inv(self) -> np.ndarray:
        return np.linalg.inv(self.S)

    def motor_torque_map(self) -> np.ndarray:
        """Coefficients of tau in (Q1, Q2): the motor's virtual power on each q."""
        S = self.S
        return S[1] - S[0]

    def excess_torque_map(self) -> np.ndarray:
        """Coefficients of tau in (Q1, Q2) with the reaction torque counted twice."""
        S = self.S
        return S[1] - 2.0 * S[0]

    def observables(self, q: np.ndarray, dq: np.ndarray | None = None):
        """Map coordinates (shape (..., 2)) to (theta_b, theta_p) and their rates."""
        th = np.asarray(q) @ self.S.T
        if dq is None:
            return th
        return th, np.asarray(dq) @ self.S.T

    def coordinates(self, theta: np.ndarray, dtheta: np.ndarray | None = None):
        """Inverse of :meth:`observables`."""
        Si = self.S_inv
        q = np.asarray(theta) @ Si.T
        if dtheta is None:
            return q
        return q, np.asarray(dtheta) @ Si.T


FORMULATIONS: dict[str, Formulation] = {
    f.name: f
    for f in (
        Formulation("A", "Absolute pendulum angle, relative ball angle in same direction",
                    "theta_b - theta_p: ball relative to pendulum, same sense (= -motor angle)",
                    "pendulum absolute angle, ccw", ((1, 1), (0, 1))),
        Formulation("B", "Absolute ball angle, absolute pendulum angle in opposite direction",
                    "ball absolute angle, clockwise (x = x0 + R q1)",
                    "pendulum absolute angle, ccw", ((-1, 0), (0, 1))),
        Formulation("C", "Absolute ball angle, relative pendulum angle in same direction",
                    "ball absolute angle, ccw (x = x0 - R q1)",
                    "motor angle theta_p - theta_b, ccw", ((1, 0), (1, 1))),
        Formulation("D", "Absolute ball angle, relative pendulum angle in opposite direction",
                    "ball absolute angle, clockwise (x = x0 + R q1)",
                    "motor angle theta_p - theta_b, ccw", ((-1, 0), (-1, 1))),
        Formulation("E", "Absolute ball angle, absolute pendulum angle in same direction",
                    "ball absolute angle, ccw (x = x0 - R q1)",
                    "pendulum absolute angle, ccw", ((1, 0), (0, 1))),
        Formulation("F", "Absolute pendulum angle, relative ball angle in opposite direction",
                    "motor angle theta_p - theta_b, ccw (ball = q2 - q1)",
                    "pendulum absolute angle, ccw", ((-1, 1), (0, 1))),
    )
}
