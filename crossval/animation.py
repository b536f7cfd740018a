"""``crossval animate`` and the report's clips: a system's run rendered with its analytic ghost."""
from __future__ import annotations

import os
import time
from pathlib import Path

from .core.errors import UsageError

#: the report's clips: real time would be long, so at most this many frames (the speed-up
#: is stamped on every frame)
REPORT_FRAMES = 150


def render(system, result, scenario: str, out: Path, *, fps: float = 30, width: int = 480,
           height: int = 360, max_frames: int | None = None, poster: Path | None = None):
    """Render one finished scenario of ``result``; returns the renderer's AnimationInfo or None.

    ``poster``: also write the first frame there (PNG).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    from .core.animate import render_animation
    spec = system.animation(result, scenario)
    if spec is None:
        return None
    return render_animation(spec.model, spec.times, spec.twin_qpos, spec.ghost_qpos, out,
                            difference=spec.difference, difference_label=spec.difference_label,
                            fps=fps, width=width, height=height, max_frames=max_frames,
                            poster=poster, **spec.options)


def caption(system, scenario: str, info) -> str:
    """The clip's caption: what is drawn, and how fast it plays."""
    from .core.animate import speed_text
    return (f"{system.title}, {scenario}: the MuJoCo twin (solid) and the analytic model (outline, drawn "
            f"over the twin so that it shows where they coincide); under it, their difference against "
            f"time, the marker at the frame's time. Plays at {speed_text(info.playback_speed)} "
            f"({info.n_frames} frames at {info.fps:g} per second).")


def animate(system, scenario: str, out: Path, mjcf=None, *, fps: float = 30, width: int = 480,
            height: int = 360, max_frames: int | None = None, progress=None):
    """Run one scenario (quick mode) and render it; the output is checked before the run."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    from .core.animate_video import video_format
    from .core.atomic import check_writable_file
    from .core.harness import run

    check_writable_file(out)
    video_format(Path(out), width, height)
    t0 = time.perf_counter()
    result = run(system, [mjcf] if mjcf else None, [scenario], quick=True, checks=False,
                 progress=progress)
    sim_s = time.perf_counter() - t0
    info = render(system, result, scenario, Path(out), fps=fps, width=width, height=height,
                  max_frames=max_frames)
    if info is None:
        raise UsageError(f"system {system.name} has no animation")
    return info, sim_s
