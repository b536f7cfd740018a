"""The Sphericle's animation: the MuJoCo twin (shell and cart) with the analytic dynamic
model as its ghost, put into the same model by the twin's own state mapping
(:func:`.twin.qpos_from_state`, the inverse of the observation :func:`.twin.state_from`).

Only the cart is ghosted (:data:`GHOST_BODIES`). The camera follows the shell
(:func:`crossval.core.animate_draw.track_body`) over a floor grid; the frame text is the floor-track
difference |xy MuJoCo - xy analytic| [m].  The ghost's shell centre sits at rho (the
analytic model has no contact penetration).
"""
from __future__ import annotations

import numpy as np

from crossval.core.contract import AnimationSpec
from crossval.core.mjcf import load_model

from .comparisons import states
from .sides import ANALYTIC, MUJOCO
from .twin import qpos_from_state

FRAMES_PER_S = 30.0
#: ghosted bodies: the cart (its wheels and box show its orientation). The shell is an isotropic
#: featureless sphere whose ghost would only veil the twin: its orientation cannot be seen, and its
#: position is the floor track, written on every frame.
GHOST_BODIES = ("cart",)
#: camera distance [m], azimuth and elevation [deg]: the 0.3 m shell and ~1 m of floor around it
CAMERA = dict(distance=1.1, azimuth=135.0, elevation=-30.0)
#: floor grid spacing [m] under the tracking camera
GRID_M = 0.1


def animation(result, scenario: str) -> AnimationSpec | None:
    """The twin's qpos and the analytic run's, ~30 samples per second (None without both runs)."""
    runs = result.scenarios[scenario].runs
    if MUJOCO not in runs or ANALYTIC not in runs or "qpos" not in runs[MUJOCO]:
        return None
    from crossval.core.animate_draw import floor_grid, track_body
    model = load_model(result.mjcfs[0])
    ref, tw = runs[ANALYTIC], runs[MUJOCO]
    n = min(len(ref.time), len(tw.time))
    step = max(1, int(round(1.0 / FRAMES_PER_S / (ref.time[1] - ref.time[0]))))
    idx = np.arange(0, n, step)
    a = states(ref)
    rho = result.params.shell_radius
    ghost = np.array([qpos_from_state(model, a[i], rho) for i in idx])
    error = np.hypot(*(tw["xy"][idx] - ref["xy"][idx]).T)
    xy = tw["xy"]
    # the camera follows the shell: a floor grid (0.1 m squares) over its track shows the motion
    grid = floor_grid(xy.min(0) - 0.8, xy.max(0) + 0.8, GRID_M)
    options = {"camera": track_body(model, "shell", **CAMERA), "ghost_bodies": GHOST_BODIES,
               "ghost_rgba": (1.0, 0.45, 0.0, 0.0), "extra_lines": grid, "line_rgba": (0.3, 0.3, 0.3, 1.0)}
    return AnimationSpec(model, ref.time[idx], tw["qpos"][idx], ghost, error,
                         "|xy MuJoCo - analytic| [m]", options)
