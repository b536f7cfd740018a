"""The shell pendulum's animation: a MuJoCo twin with formulation C as its ghost."""
from __future__ import annotations

import numpy as np

from crossval.core.contract import AnimationSpec
from crossval.core.mjcf import load_model

from .sides import REFERENCE

#: floor grid spacing [m] under the clip's tracking camera
GRID_M = 0.25
from .twin import ShellPendulumSim


def animation(result, scenario: str, twin: str = "mujoco_contact") -> AnimationSpec | None:
    """The contact twin (or the planar one) and the analytic C trajectory put into its qpos."""
    runs = result.scenarios[scenario].runs
    label = twin if twin in runs else next((k for k in runs if k in ("mujoco_contact", "mujoco_planar")), None)
    if label is None or REFERENCE not in runs:
        return None
    path = next(p for p in result.mjcfs if ShellPendulumSim(load_model(p), p).layout.kind
                == label.removeprefix("mujoco_"))
    sim = ShellPendulumSim(load_model(path), path)
    ref, tw = runs[REFERENCE], runs[label]
    step = max(1, int(round(1.0 / 30.0 / (ref.time[1] - ref.time[0]))))   # ~30 samples per s
    idx = np.arange(0, len(ref.time), step)
    ghost = np.array([sim.qpos_at((ref["ball_angle"][i], ref["pendulum_angle"][i]),
                                  (ref["ball_rate"][i], ref["pendulum_rate"][i])) for i in idx])
    from crossval.core.animate_draw import floor_grid, track_body
    camera = track_body(sim.model, "shell", distance=1.6, azimuth=90.0, elevation=-12.0)
    x = tw["ball_position"]
    # the camera follows the ball: a floor grid (0.25 m squares) over its travel shows that it rolls
    grid = floor_grid((min(x.min(), 0.0) - 1.5, -1.5), (max(x.max(), 0.0) + 1.5, 1.5), GRID_M)
    return AnimationSpec(sim.model, ref.time[idx], tw["qpos"][idx], ghost,
                         np.abs(tw["ball_position"][idx] - ref["ball_position"][idx]),
                         f"|x MuJoCo - x analytic C| [m], {label.removeprefix('mujoco_')} twin",
                         {"camera": camera, "ghost_rgba": (1.0, 0.4, 0.0, 0.0), "extra_lines": grid,
                          "line_rgba": (0.3, 0.3, 0.3, 1.0)})
