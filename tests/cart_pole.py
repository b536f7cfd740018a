"""A cart-pole brought through the public API, correct and with five plausible mistakes.

The analytic models of ``tests/data/cart_pole.xml`` (state ``[x, theta, x', theta']``, input
the cart force ``F`` [N]): ``lagrange()`` derives the correct one with
``sympy.physics.mechanics.LagrangesMethod``; ``hand(defect)`` writes ``M(q) q'' = f`` by hand,
correct (``defect=None``) or with one mistake of :data:`DEFECTS`, so that the equation-level
check must name it.  COM of the pole at ``lz`` [m] along its axis (lz < 0: below the hinge)::

    M = [[Mc + mp, mp lz cos th], [mp lz cos th, mp lz^2 + Ip]]
    f = [F - cx x' + mp lz sin th th'^2,  -ct th' - mp gz lz sin th]      (gz = -9.81 m/s^2)
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import numpy as np

from analytic.mechanics import MechanicsModel
from crossval.api import ModelSystem
from crossval.core import Scenario, Tolerance
from crossval.core.signals import OpenLoop, Step

MJCF = Path(__file__).resolve().parent / "data" / "cart_pole.xml"
PARAMETERS = {"Mc": "body:cart.mass[0]", "mp": "body:pole.mass[0]", "lz": "body:pole.ipos[2]",
              "Ip": "body:pole.inertia[1]", "cx": "joint:slide.damping[0]",
              "ct": "joint:hinge.damping[0]", "gz": "opt.gravity[2]"}
PARAM_NAMES = tuple(PARAMETERS)
STATES = ("x", "theta", "x_dot", "theta_dot")
#: the mistakes, and what the check must name: {defect: {(equation, kind, name): coefficient}}
DEFECTS = {
    "gravity_sign": {("theta_dot", "configuration", "gravity and springs"): None},
    "inertia": {("theta_dot", "inertia", "M[theta_dot, theta_dot]"): None},
    "coriolis": {("x_dot", "velocity", "even in the speeds (Coriolis, centrifugal)"): None},
    "damping_joint": {("x_dot", "velocity", "odd in the speeds (damping)"): None,
                      ("theta_dot", "velocity", "odd in the speeds (damping)"): None},
    "input_gain": {("x_dot", "input", "F"): 1.0},
}


def mass(defect, t, x, u, p):
    Mc, mp, lz, Ip = p[0], p[1], p[2], p[3]
    c = np.cos(x[1])
    extra = 0.5 * Ip if defect == "inertia" else 0.0
    return np.array([[Mc + mp, mp * lz * c], [mp * lz * c, mp * lz * lz + Ip + extra]])


def forcing(defect, t, x, u, p):
    mp, lz, cx, ct, gz = p[1], p[2], p[4], p[5], p[6]
    s = np.sin(x[1])
    gain = 2.0 if defect == "input_gain" else 1.0
    cori = 0.0 if defect == "coriolis" else mp * lz * s * x[3] ** 2
    g = -1.0 if defect == "gravity_sign" else 1.0
    cx_, ct_ = (cx + ct, 0.0) if defect == "damping_joint" else (cx, ct)
    return np.array([gain * u[0] - cx_ * x[2] + cori, -ct_ * x[3] - g * mp * gz * lz * s])


def _rhs(defect, t, x, u, p):
    acc = np.linalg.solve(mass(defect, t, x, u, p), forcing(defect, t, x, u, p))
    return np.array([x[2], x[3], acc[0], acc[1]])


def hand(defect: str | None = None, with_mass: bool = True) -> MechanicsModel:
    """The model written by hand (``defect`` one of :data:`DEFECTS` or None)."""
    return MechanicsModel.from_function(
        partial(_rhs, defect), state_names=STATES, param_names=PARAM_NAMES, input_names=("F",),
        n_q=2, mass_matrix=partial(mass, defect) if with_mass else None)


def lagrange() -> MechanicsModel:
    """The correct model from ``sympy.physics.mechanics.LagrangesMethod``."""
    import sympy as sp
    from sympy.physics import mechanics as me
    x, th = me.dynamicsymbols("x theta")
    F = me.dynamicsymbols("F")
    Mc, mp, lz, Ip, cx, ct, gz = sp.symbols("Mc mp lz Ip cx ct gz", real=True)
    N = me.ReferenceFrame("N")
    B = N.orientnew("B", "Axis", (th, N.y))
    O = me.Point("O")
    O.set_vel(N, 0)
    C = O.locatenew("C", x * N.x)
    C.set_vel(N, x.diff() * N.x)
    G = C.locatenew("G", lz * B.z)
    G.v2pt_theory(C, N, B)
    cart = me.Particle("cart", C, Mc)
    pole = me.RigidBody("pole", G, B, mp, (me.inertia(B, 0, Ip, 0), G))
    pole.potential_energy = -mp * gz * G.pos_from(O).dot(N.z)
    cart.potential_energy = 0
    L = me.Lagrangian(N, cart, pole)
    forces = [(C, (F - cx * x.diff()) * N.x), (B, -ct * th.diff() * N.y)]
    lm = me.LagrangesMethod(L, [x, th], forcelist=forces, frame=N)
    lm.form_lagranges_equations()
    return MechanicsModel.from_lagrange(lm, [x, th], [Mc, mp, lz, Ip, cx, ct, gz], [F])


def to_mujoco(model, data, t, x, u, p, flip: bool = False):
    data.qpos[:2] = x[:2]
    data.qvel[:2] = (x[2], -x[3] if flip else x[3])


def system(name: str, model: MechanicsModel, flip: bool = False) -> ModelSystem:
    """A ModelSystem of ``model`` (not registered); ``flip`` puts a sign error in the map."""
    scenario = Scenario("push", 2.0, 0.01, partial(OpenLoop, {"F": Step(0.5)}, 0.01),
                        "a 0.5 N push for 2 s from rest, pole hanging",
                        {"theta": 0.3})
    return ModelSystem(
        name=name, title=f"Cart-pole ({name})", citation="test model", mjcf=MJCF, model=model,
        parameters=PARAMETERS, inputs={"F": "push"}, to_mujoco=partial(to_mujoco, flip=flip),
        observe_mujoco=lambda m, d: {"x": float(d.qpos[0])},
        observe_model=lambda t, x, u, p: {"x": float(x[0])}, scenario_list=[scenario],
        tolerances={"x": Tolerance(1e-6, "test")},
        units={"x_dot": "m/s", "theta_dot": "rad/s"})


# -- two inputs, for the tests of inputs by name ---------------------------------------------
MJCF_TWO = Path(__file__).resolve().parent / "data" / "cart_pole_two_inputs.xml"


def _rhs_two(t, x, u, p):
    f = forcing(None, t, x, u[:1], p)
    f[1] += u[1]                                  # the hinge torque T [N m]
    acc = np.linalg.solve(mass(None, t, x, u, p), f)
    return np.array([x[2], x[3], acc[0], acc[1]])


def two_input_model() -> MechanicsModel:
    """The cart-pole driven by the cart force F [N] and the hinge torque T [N m], in that order."""
    return MechanicsModel.from_function(_rhs_two, state_names=STATES, param_names=PARAM_NAMES,
                                        input_names=("F", "T"), n_q=2,
                                        mass_matrix=partial(mass, None))


def two_input_system(name: str, law: dict, parameters=None, inputs=None, premises=()) -> ModelSystem:
    scenario = Scenario("drive", 1.0, 0.01, partial(OpenLoop, law, 0.01), "push and twist",
                        {"theta": 0.2})
    return ModelSystem(
        name=name, title=f"Cart-pole, two inputs ({name})", citation="test model", mjcf=MJCF_TWO,
        model=two_input_model(), parameters=parameters or PARAMETERS,
        inputs=inputs or {"F": "push", "T": "twist"}, to_mujoco=to_mujoco,
        observe_mujoco=lambda m, d: {"x": float(d.qpos[0]), "theta": float(d.qpos[1])},
        observe_model=lambda t, x, u, p: {"x": float(x[0]), "theta": float(x[1])},
        scenario_list=[scenario], tolerances={"x": Tolerance(1e-6, "test"),
                                              "theta": Tolerance(1e-6, "test")},
        premise_list=list(premises))
