"""The simulations of each scenario, as picklable :class:`~crossval.core.contract.Side` objects.

Every side is a :func:`functools.partial` of a module-level function of this
module whose arguments are the MJCF path (a string), the parameters and the
scenario, so that sides run on several processes with results identical to a
serial run.  Labels (the names used in ``summary.json``):

``mujoco``, ``mujoco(2dt)``
    the twin as loaded, and recompiled at twice its timestep (step doubling);
``analytic:dynamic``, ``analytic:dynamic(printed N)``
    the dynamic model (and the print's N, not in quick mode), started from the
    twin's settled state;
``mujoco(small)``, ``mujoco(small,2dt)``, ``analytic:linear_longitudinal``
    the straight run's input x 0.1 against the linear longitudinal model;
``analytic:kinematic(u1,u2 measured)``, ``analytic:kinematic(chart, g1)``
    eq. 3 fed with the twin's odometry, in global form and in the chart;
``mujoco(dt=...)``
    the turning run's timestep sweep (not in quick mode; :mod:`.convergence`).
"""
from __future__ import annotations

import time
from functools import partial
from pathlib import Path
from typing import Sequence

import numpy as np

from analytic.sphericle import dynamics as dyn
from analytic.sphericle import kinematics as kin
from analytic.sphericle.params import Params
from analytic.sphericle.rotations import quat_to_mat, quats_to_mats, shell_chart
from crossval.core.contract import Scenario, Side
from crossval.core.errors import UsageError
from crossval.core.signals import held_samples
from crossval.core.trajectory import Trajectory

from . import convergence, twin
from .scenarios import SMALL_INPUT, TRACK_WINDOW, Scaled

MUJOCO, DOUBLED, ANALYTIC, PRINTED_N = "mujoco", "mujoco(2dt)", "analytic:dynamic", "analytic:dynamic(printed N)"
SMALL, SMALL_DOUBLED, LINEAR = "mujoco(small)", "mujoco(small,2dt)", "analytic:linear_longitudinal"
KINEMATIC, CHART = "analytic:kinematic(u1,u2 measured)", "analytic:kinematic(chart, g1)"
RICHARDSON = "mujoco(richardson)"
UNITS = {"xy": "m", "shell_quat": "1", "cart_quat": "1", "nu": "rad/s", "energy": "J", "xi": "rad, rad/s"}


def _law(scenario: Scenario, scale: float | None):
    law = scenario.law()
    return law if scale is None else Scaled(law, scale)


def run_mujoco(path: str, params: Params, scenario: Scenario, timestep_factor: float = 1.0,
               scale: float | None = None, t_final: float | None = None,
               timestep: float | None = None, label: str = MUJOCO) -> Trajectory:
    """The twin on ``scenario`` (timestep x ``timestep_factor`` or ``timestep`` [s]; input x ``scale``)."""
    if timestep is None and timestep_factor != 1.0:
        timestep = timestep_factor * twin.compile_model(path).opt.timestep
    model = twin.compile_model(path, timestep)
    traj = twin.simulate(model, Path(path), params, _law(scenario, scale),
                         scenario.t_final if t_final is None else t_final, scenario.initial, label)
    traj.meta["as_loaded"] = timestep is None
    return traj


def run_dynamic(path: str, params: Params, scenario: Scenario, printed_n: bool = False,
                t_final: float | None = None, label: str = ANALYTIC) -> Trajectory:
    """The analytic dynamic model on ``scenario``, from the twin's settled state at t = 0."""
    x0 = twin.initial_state(Path(path), params, scenario.initial)
    return dynamic_from(x0, params, scenario, printed_n, t_final, label)


def dynamic_from(x0: np.ndarray, params: Params, scenario: Scenario, printed_n: bool = False,
                 t_final: float | None = None, label: str = ANALYTIC) -> Trajectory:
    """The analytic dynamic model on ``scenario`` from the 14-state ``x0`` at t = 0."""
    law = scenario.law()
    n = int(round((scenario.t_final if t_final is None else t_final) / law.period))
    cols = _columns(law)
    if law.feedback:
        law.reset()
        inputs = lambda k, t, x: _model_inputs(law(k, t, twin.observation(x)), cols)     # noqa: E731
    else:
        inputs = _model_inputs(held_samples(law, n), cols)
    states, held, meta = dyn.simulate(params, x0, inputs, law.period, n, printed_n=printed_n)
    energy = dyn.energy_series(states, params)
    signals = {"xy": states[:, :2], "shell_quat": states[:, 2:6], "cart_quat": states[:, 6:10],
               "nu": states[:, 10:14], "energy": energy}
    return Trajectory(label, np.arange(len(states)) * law.period, signals,
                      {name: held[:, j] for j, name in enumerate(MODEL_INPUTS)}, {}, meta, UNITS)


#: the analytic model's inputs (u_f [N], u_tau [N m]), named after the actuators that carry them
MODEL_INPUTS = ("drive_forward", "drive_turn")


def _columns(law) -> list[int | None]:
    """Index of each model input among the law's channels (None: not driven, held at 0 on both sides)."""
    unknown = [c for c in law.names if c not in MODEL_INPUTS]
    if unknown:
        raise UsageError(f"input channel {unknown[0]!r} is not a Sphericle input ({', '.join(MODEL_INPUTS)})")
    return [law.names.index(c) if c in law.names else None for c in MODEL_INPUTS]


def _model_inputs(u: np.ndarray, cols: list[int | None]) -> np.ndarray:
    """(u_f, u_tau) from the law's values (per period: rows), by channel name."""
    u = np.asarray(u, float)
    return np.stack([u[..., j] if j is not None else np.zeros(u.shape[:-1]) for j in cols], axis=-1)


def run_linear(params: Params, scenario: Scenario, scale: float) -> Trajectory:
    """The linear longitudinal (force-input) model under the scenario's forward input x ``scale``.

    Needs sympy (the cached symbolic model, :func:`analytic.sphericle.linear.longitudinal_numeric`)
    and scipy.linalg (``expm``): imported here, not with this module.
    """
    from analytic.sphericle import linear as lin
    law = Scaled(scenario.law(), scale)
    held = held_samples(law, scenario.periods)
    t0 = time.perf_counter()
    xi = lin.simulate_longitudinal(params, held[:, list(law.names).index("drive_forward")], law.period)
    return Trajectory(LINEAR, np.arange(len(xi)) * law.period, {"xi": xi},
                      {name: held[:, j] for j, name in enumerate(law.names)}, {},
                      {"wall_s": time.perf_counter() - t0, "integrator": "exact ZOH (expm)"}, UNITS)


def kinematic_inputs(mujoco: Trajectory, period: float):
    """(q0, u1, u2, e3_h) of the kinematic model from the twin's run (hold ``period`` [s]).

    u1 = -rho w_uy (period mean; the wheels' rolling speed on the inner surface),
    u2 = the cart's absolute heading rate (period difference of the yaw of the cart's
    x axis projected on the floor; w_uz differs from it by the tilt coupling), q0 the
    twin's start, e3_h the horizontal part of the cart's radial axis [m/m].
    """
    r_u = quats_to_mats(mujoco["cart_quat"])
    yaw = np.unwrap(np.arctan2(r_u[:, 1, 0], r_u[:, 0, 0]))
    u2 = np.diff(yaw) / period
    xy, qs = mujoco["xy"][0], mujoco["shell_quat"][0]
    q0 = np.array([xy[0], xy[1], *shell_chart(quat_to_mat(qs)), yaw[0]])
    return q0, mujoco["odometry_u1"], u2, r_u[:, :2, 2]


def run_kinematic(params: Params, scenario: Scenario, route: str, mujoco: Trajectory) -> Trajectory:
    """Eq. 3 fed with the twin's odometry: ``route`` "global" (quaternion) or "chart" (g1, g2)."""
    q0, u1, u2, _ = kinematic_inputs(mujoco, scenario.hold_period)
    t0 = time.perf_counter()
    rho = params.shell_radius
    if route == "global":
        k = kin.integrate_global(q0, u1, u2, scenario.hold_period, rho)
        signals = {"xy": k["xy"], "shell_rotation": k["R_s"], "chart": k["chart"]}
        label = KINEMATIC
    else:
        qc = kin.integrate_chart_held(q0, u1, u2, scenario.hold_period, rho)
        signals = {"xy": qc[:, :2], "q": qc}
        label = CHART
    return Trajectory(label, np.arange(len(u1) + 1) * scenario.hold_period, signals,
                      {"u1": u1, "u2": u2}, {}, {"wall_s": time.perf_counter() - t0})


def _twin(path, params, scenario, label, cost, **kw) -> Side:
    return Side(label, "mujoco", partial(run_mujoco, path, params, scenario, label=label, **kw), cost)


def build(params: Params, mjcfs: Sequence[Path], scenario: Scenario, quick: bool = False) -> list[Side]:
    """Every simulation ``scenario`` needs (the printed-N variant only when not ``quick``)."""
    if len(mjcfs) != 1:
        raise UsageError(f"the Sphericle has one MuJoCo twin per robot; got {len(mjcfs)} MJCF files "
                         "(run them one at a time)")
    path = str(mjcfs[0])
    t = scenario.t_final
    sides = [_twin(path, params, scenario, MUJOCO, t),
             _twin(path, params, scenario, DOUBLED, t / 2, timestep_factor=2.0)]
    if scenario.name == "kinematic":
        return sides[:1] + [
            Side(KINEMATIC, "analytic", partial(run_kinematic, params, scenario, "global"), 0.2, (MUJOCO,)),
            Side(CHART, "analytic", partial(run_kinematic, params, scenario, "chart"), 0.2, (MUJOCO,))]
    sides.append(Side(ANALYTIC, "analytic", partial(run_dynamic, path, params, scenario), t))
    if scenario.name == "turning" and not quick:
        sides.append(Side(PRINTED_N, "analytic", partial(run_dynamic, path, params, scenario, True,
                                                         min(t, TRACK_WINDOW), PRINTED_N), TRACK_WINDOW))
        sides += convergence.sides(path, params, scenario, twin.compile_model(path).opt.timestep, run_mujoco)
    if scenario.name == "straight" and not scenario.law().feedback:   # the linear model's ZOH is open-loop
        sides += [_twin(path, params, scenario, SMALL, t, scale=SMALL_INPUT),
                  _twin(path, params, scenario, SMALL_DOUBLED, t / 2, timestep_factor=2.0, scale=SMALL_INPUT),
                  Side(LINEAR, "analytic", partial(run_linear, params, scenario, SMALL_INPUT), 0.1)]
    return sides
