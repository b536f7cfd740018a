"""The turntable with a table whose rate changes: a moving constraint fed its rate.

The ball rolls on the table of ``turntable.xml``, now spun up from 1 to 2 rad/s over 5 s
(``Ramp``).  The rolling constraint moves with the table, so the model needs the table's
angular acceleration as well as its rate: derived with ``input_rates="supplied"``, its inputs
are ``Omega`` and ``dOmega/dt``.  Only ``Omega`` drives an actuator (the table's velocity
servo); ``dOmega/dt`` is the rate of the same law, computed from it (the ``Ramp``'s slope at
each period's sample instant), so both sides see one table motion:

* MuJoCo: the servo holds each period's rate, sampled at the period's middle: a staircase
  centred on the ramp, each step a small jump that the contact turns into an impulse on the
  ball (it picks up k/(1+k) of the table point's velocity change);
* the model: the held rate and the ramp's slope, whose integral over a period is that jump.

With ``input_rates="held"`` the model would take dOmega/dt = 0: a table whose rate never
changes between samples, so the ball would never feel the spin-up (measured: see the
README). ``crossval --systems examples/turntable/ramped_table_system.py run ramped_table``.
"""
from __future__ import annotations

import sys
from dataclasses import replace
from functools import partial
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from crossval.api import (MechanicsModel, OpenLoop, Ramp, Scenario, Tolerance,  # noqa: E402
                          register)

import turntable_system as base  # noqa: E402


def _derive(rates: str) -> MechanicsModel:
    from turntable_model import derive
    d = derive()
    return MechanicsModel.from_kane(d.kane, d.q, d.u, d.params, d.inputs, outputs=d.outputs,
                                    input_rates=rates)


MODEL = MechanicsModel.cached(partial(_derive, "supplied"), sources=[HERE / "turntable_model.py"],
                              name="turntable_supplied")

#: the spin-up: 1 rad/s at t = 0 to 2 rad/s at t = 5 s, then held [rad/s]
SPIN_UP = Ramp(0.2, 0.0, 5.0, 1.0)
#: hold period [s]: 10 MuJoCo steps; the staircase's own error is second order in it
HOLD = 0.0025
RAMP = Scenario("spin_up", 10.0, HOLD, partial(OpenLoop, {"Omega": SPIN_UP}, HOLD),
                "table spun up from 1 to 2 rad/s over 5 s, then held; ball rolling from (0.4, 0) "
                "m at 0.1 m/s, spin 2 rad/s", {"x": 0.4, "q0": 1.0, "v_y": 0.1, "omega_z": 2.0})
AIM = Tolerance(2e-4, "the engine's contact slip (first order in the MuJoCo step, as for the "
                "constant table, and growing with the table's rate, to 2 rad/s here: measured "
                "1.38e-4 m at dt = 2.5e-4 s, 8.8e-5 m at 1.25e-4 s) plus the staircase of held "
                "rates, centred on the ramp by the midpoint samples, second order in the hold "
                "period (measured 4.0e-4 / 1.65e-4 / 1.38e-4 m at 10 / 5 / 2.5 ms)")


def to_mujoco(model, data, t, x, u, p):
    """As the turntable's; the table's angle that of a table at rate ``u[0]`` now that has
    been turning up at ``u[1]``: ``Omega t - dOmega/dt t^2 / 2`` (its rate is then Omega)."""
    base.to_mujoco(model, data, t, x, u[:1], p)
    data.qpos[model.joint("table_hinge").qposadr[0]] = u[0] * t - 0.5 * u[1] * t * t


def to_mujoco_many(model, t, X, U, p):
    """``to_mujoco`` at many states at once (the equation check's speed-up; replacing
    ``to_mujoco`` means replacing this too: the check compares the two and names a mismatch)."""
    fields = base.SYSTEM.to_mujoco_many(model, t, X, U[:, :1], p)
    fields["qpos"][:, model.joint("table_hinge").qposadr[0]] = U[:, 0] * t - 0.5 * U[:, 1] * t * t
    return fields


SYSTEM = register(replace(
    base.SYSTEM, name="ramped_table", title="Ball on a spinning-up turntable (a moving constraint)",
    mjcf=HERE / "ramped_table.xml",
    required_names={"actuator": ("table_motor",), "text": ("ramped_table",)},
    model=MODEL, to_mujoco=to_mujoco, to_mujoco_many=to_mujoco_many, scenario_list=[RAMP],
    tolerances={"centre_xy": AIM},
    closed_form=None, convergence=None,
    notes="The table's rate changes: the model is fed its rate and its angular acceleration "
          "(the ramp's slope), both from one law (`input_rates=\"supplied\"`)."))
