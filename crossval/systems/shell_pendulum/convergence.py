"""Convergence of the planar MuJoCo twin against the analytic model in the timestep.

For each integrator (RK4, implicitfast) and timestep dt the planar MJCF is
recompiled with :class:`mujoco.MjSpec` (timestep, integrator, and the rolling
coupling's stiffness scaled with the step, critically damped, b = 2 sqrt(k):
``sqrt(k) dt = 1`` for RK4, which is how the shipped file is set at its own
step, and ``sqrt(k) dt = 1/2`` for implicitfast, MuJoCo's own refsafe limit
timeconst = 2 dt, since its Euler-type update of the constraint is unstable
at 1; a fixed stiffness would be unstable at the large steps).  The open-loop
pulse is held over 4 ms (a multiple of every dt studied), and the error is the
max ball-position difference to formulation C integrated tightly under the
same held input.

The observed order is the least-squares slope of log(error) against log(dt).
Two error sources are expected: the integrator's own (order 1 for
implicitfast, 4 for RK4) and the coupling's softness, whose violation
(1 - d) a0 / (d k) is proportional to dt^2 under this scaling.  The study
reports both the position error and the measured coupling violation, so a
reader sees which one dominates.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from analytic.shell_pendulum.numeric import numeric_model
from analytic.shell_pendulum.simulate import TIGHT, simulate
from crossval.signals import OpenLoop, RaisedCosinePulse

from .mujoco_side import ShellPendulumSim

HOLD = 4e-3
DEFAULT_STEPS = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
INTEGRATORS = ("RK4", "implicitfast")
#: sqrt(k) dt of the rolling coupling, per integrator (see the module docstring)
STIFFNESS_STEP = {"RK4": 1.0, "implicitfast": 0.5}


@dataclass(frozen=True)
class ConvergencePoint:
    integrator: str
    timestep: float
    position_error_m: float
    coupling_violation_m: float
    wall_s: float


def _variant(path: Path, dt: float, integrator: str) -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_file(str(path))
    spec.option.timestep = dt
    spec.option.integrator = {"RK4": mujoco.mjtIntegrator.mjINT_RK4,
                              "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[integrator]
    k = (STIFFNESS_STEP[integrator] / dt) ** 2
    spec.equality("rolling").solref = [-k, -2.0 * np.sqrt(k)]
    return spec.compile()


def convergence_study(path: str | Path, t_final: float = 10.0, steps=DEFAULT_STEPS,
                      integrators=INTEGRATORS) -> tuple[list[ConvergencePoint], dict[str, float]]:
    """Run the study; return the points and the observed order per integrator."""
    path = Path(path)
    law = OpenLoop(RaisedCosinePulse(1.0, 5.0), HOLD)
    base = ShellPendulumSim(mujoco.MjModel.from_xml_path(str(path)), path)
    ref = simulate(numeric_model("C", base.params), law, t_final, TIGHT)
    points = []
    for integ in integrators:
        for dt in steps:
            sim = ShellPendulumSim(_variant(path, dt, integ), path)
            t0 = time.perf_counter()
            traj = sim.simulate(law, t_final)
            err = float(np.max(np.abs(traj["ball_position"] - ref["ball_position"])))
            viol = float(np.max(np.abs(traj.metadata["coupling_violation"])))
            points.append(ConvergencePoint(integ, dt, err, viol, time.perf_counter() - t0))
    orders = {}
    for integ in integrators:
        pts = [p for p in points if p.integrator == integ]
        x = np.log([p.timestep for p in pts])
        y = np.log([p.position_error_m for p in pts])
        orders[integ] = float(np.polyfit(x, y, 1)[0])
    return points, orders
