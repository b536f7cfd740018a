"""The benchmarks' stepping clock: it counts MuJoCo's stepping once per call, and restores MuJoCo."""
from __future__ import annotations

import importlib.util
import time

import mujoco
import mujoco.rollout
import numpy as np

from conftest import ROOT

_spec = importlib.util.spec_from_file_location("_bench_timing", ROOT / "benchmarks" / "_timing.py")
_timing = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_timing)

PENDULUM = """<mujoco><option timestep="0.001"/><worldbody><body><joint type="hinge" axis="0 1 0"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.02" mass="1"/></body></worldbody></mujoco>"""


def test_clock_counts_stepping_once_and_restores_mujoco():
    step, roll = mujoco.mj_step, mujoco.rollout.Rollout.rollout
    model = mujoco.MjModel.from_xml_string(PENDULUM)
    data = mujoco.MjData(model)
    data.qpos[0] = 1.0
    with _timing.SteppingClock() as clock:
        t0 = time.process_time()
        mujoco.mj_step(model, data, nstep=20_000)
        for _ in range(100):                       # one step per call, as a Python loop does
            mujoco.mj_step(model, data)
        state = np.empty((1, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
        mujoco.mj_getState(model, data, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        # the module-level rollout goes through Rollout.rollout: counted once, not twice
        mujoco.rollout.rollout(model, data, state, nstep=20_000)
        spent = time.process_time() - t0
    assert clock.calls == 102
    assert 0.0 < clock.mujoco_s <= spent
    assert clock.mujoco_s > 0.5 * spent             # the stepping is nearly all of this block
    assert (mujoco.mj_step, mujoco.rollout.Rollout.rollout) == (step, roll)
