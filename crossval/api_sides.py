"""The runs of a :class:`~crossval.api.ModelSystem`: its analytic reference, its MuJoCo twin,
its study, and the measures its comparisons and premises judge.

Module-level functions (picklable: the system is found by name in the registry), run on the
harness's forked processes. The analytic reference integrates the user's model under the
scenario's held inputs (:func:`analytic.zoh.integrate_held`); the twin steps MuJoCo over the
same held values, observing after ``mj_forward`` at each hold instant.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

import mujoco
import numpy as np

from analytic.zoh import IntegrationError, integrate_held

from .core.contract import Scenario
from .core.errors import SimulationError
from .core.metrics import max_abs, motion
from .core.mjcf import check_data, load_model
from .core.signals import steps_per_period
from .core.studies import convergence_study
from .core.trajectory import Trajectory

if TYPE_CHECKING:
    from .api import ModelSystem


def _system(name: str) -> ModelSystem:
    from .systems import get_system
    return get_system(name)


def _analytic_side(name, params, scenario):
    return _analytic(_system(name), params, scenario)


def _mujoco_side(name, params, path, scenario):
    return _twin(_system(name), params, load_model(path), Path(path), scenario)


def _study(name, params, path):
    system = _system(name)
    return convergence_study(system, params, path, system.convergence)


def _max_abs(ref, cand, obs, runs):
    return max_abs(runs[ref], runs[cand], obs)


def _motion(ref, obs, runs) -> float:
    """How far the reference's observable moves from its first value (the metric's norm):
    :func:`crossval.core.metrics.motion`."""
    return motion(runs[ref][obs])


def _premise(fn, label, runs):
    value = fn(runs[label])
    return value if isinstance(value, str) else float(value)


def _refresh(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Bring ``data``'s derived quantities (poses, contacts, constraint forces) to its state:
    after ``mj_step`` they belong to the start of the step. The solver's warm start is kept,
    so the simulation itself is unchanged."""
    warm = data.qacc_warmstart.copy()
    mujoco.mj_forward(model, data)
    data.qacc_warmstart[:] = warm


def _stack(samples: list[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    return {k: np.array([s[k] for s in samples], float) for k in samples[0]}


def _analytic(system: ModelSystem, params, scenario: Scenario) -> Trajectory:
    law = scenario.law()
    p = np.asarray(params, float)
    wire = system.wiring(scenario)
    if law.feedback:
        zero = np.zeros(len(system.model.input_names))
        law.reset()

        def held(k, t, x):
            return wire.model_inputs(law(k, t, system.observe_model(t, x, zero, p)))[0]
    else:
        values = wire.held(law, scenario.periods)

        def held(k, t, x):
            return values[k]

    try:
        states, inputs, meta = integrate_held(system.model.rhs, system.initial_state(scenario),
                                              scenario.hold_period, scenario.periods, held,
                                              system.integrator, args=(p,))
    except IntegrationError as exc:
        raise SimulationError(None, f"{system.name}/analytic: {exc}") from exc
    time_ = np.arange(len(states)) * scenario.hold_period
    u = np.vstack([inputs, inputs[-1:]])
    obs = _stack([system.observe_model(t, x, ui, p) for t, x, ui in zip(time_, states, u)])
    return Trajectory("analytic", time_, obs, dict(zip(system.model.input_names, inputs.T)),
                      {"state": states}, meta, dict(system.units))


def _twin(system: ModelSystem, params, model: mujoco.MjModel, path: Path,
          scenario: Scenario) -> Trajectory:
    law = scenario.law()
    data = mujoco.MjData(model)
    x0 = system.initial_state(scenario)
    p = np.asarray(params, float)
    wire = system.wiring(scenario)
    law.reset()
    u0 = (wire.held(law, 1)[0] if not law.feedback else np.zeros(len(system.model.input_names)))
    law.reset()
    system.to_mujoco(model, data, 0.0, x0, u0, p)
    mujoco.mj_forward(model, data)
    actuators = [model.actuator(system.inputs[ch]).id for ch in law.names]
    nsub = steps_per_period(scenario.hold_period, model.opt.timestep, path)
    samples, qpos, inputs = [], [], []
    law.reset()
    start = time.perf_counter()
    for k in range(scenario.periods + 1):
        obs = dict(system.observe_mujoco(model, data))
        samples.append(obs)
        qpos.append(data.qpos.copy())
        if k == scenario.periods:
            break
        u = np.asarray(law(k, k * scenario.hold_period, obs), float)
        inputs.append(u)
        data.ctrl[actuators] = u
        mujoco.mj_step(model, data, nstep=nsub)
        if k % 64 == 63:
            check_data(model, data, path)
        _refresh(model, data)
    check_data(model, data, path)
    wall = time.perf_counter() - start
    signals = _stack(samples)
    diag = {k: v for k, v in signals.items() if k not in system.tolerances}
    diag["qpos"] = np.array(qpos)
    sig = {k: v for k, v in signals.items() if k in system.tolerances}
    return Trajectory("mujoco", np.arange(scenario.periods + 1) * scenario.hold_period, sig,
                      dict(zip(law.names, np.array(inputs).T)), diag,
                      {"wall_s": wall, "timestep": model.opt.timestep,
                       "steps": scenario.periods * nsub}, dict(system.units))
