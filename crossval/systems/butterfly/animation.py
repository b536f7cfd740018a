"""The butterfly's animation: the MuJoCo twin with model 1 as the ball's ghost.

The 3860 edge capsules (geom group :data:`~.build_mjcf.EDGE_GROUP`) are hidden; the plates'
contact lines are drawn as light lines attached to the frame (:func:`.twin.outline_polylines`).
"""
from __future__ import annotations

import numpy as np

from crossval.core.contract import AnimationSpec
from crossval.core.mjcf import load_model

from .build_mjcf import EDGE_GROUP
from .twin import Twin, outline_polylines

FRAMES_PER_S = 30.0


def animation(result, scenario: str) -> AnimationSpec | None:
    """The twin's qpos and model 1's configuration put into the same model, ~30 samples per second."""
    runs = result.scenarios[scenario].runs
    if "model1" not in runs or "mujoco" not in runs:
        return None
    from crossval.core.animate_draw import attached_polylines
    path = result.mjcfs[0]
    twin = Twin(load_model(path), result.params, path)
    ref, tw = runs["model1"], runs["mujoco"]
    n = min(len(ref.time), len(tw.time))
    step = max(1, int(round(1.0 / FRAMES_PER_S / (ref.time[1] - ref.time[0]))))
    idx = np.arange(0, n, step)
    ghost = np.array([twin.qpos_at(ref["theta"][i], ref["beta"][i]) for i in idx])
    error = np.linalg.norm(tw["ball_xz"][idx] - ref["ball_xz"][idx], axis=1)
    options = {"camera": {"lookat": (0.0, 0.0, 0.0), "distance": 0.42, "azimuth": 90.0, "elevation": 0.0},
               "hide_geom_groups": (EDGE_GROUP,), "ghost_bodies": ("ball",),
               "extra_lines": attached_polylines(twin.model, "frame", outline_polylines(result.params)),
               "line_rgba": (0.55, 0.55, 0.6, 1.0), "ghost_rgba": (0.1, 0.45, 1.0, 0.0)}
    return AnimationSpec(twin.model, ref.time[idx], tw["qpos"][idx], ghost, error,
                         "|ball MuJoCo - model 1| [m]", options)
