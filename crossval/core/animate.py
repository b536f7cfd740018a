"""Animations of a MuJoCo twin with the analytic model's trajectory drawn as a ghost.

Each video frame shows the twin at its own ``qpos`` (drawn normally) and the
analytic trajectory mapped into the same model's ``qpos`` as an *outline*: the
silhouette of the ghosted bodies, rendered in a second, segmentation pass and
painted over the frame in the ghost's colour. An overlay, not a second solid,
so the ghost shows wherever it is, also when it coincides with the twin to
1e-10 m, with no depth fight between two coincident surfaces. The time stamp,
the playback speed ("2× real time") and the current twin-analytic difference
are written in a box at the top left; under the view, a strip plots the
difference against time with a marker at the frame's time
(:mod:`crossval.core.animate_strip`).

Rendering backend
    ``mujoco.Renderer`` (offscreen OpenGL). MuJoCo picks its OpenGL platform from
    the environment variable ``MUJOCO_GL`` once, when ``mujoco`` is first
    imported. This module sets ``MUJOCO_GL=egl`` *before* importing ``mujoco`` if
    the variable is unset, which only takes effect when no other module imported
    ``mujoco`` earlier in the process; a program that imports ``mujoco`` first
    must set ``MUJOCO_GL`` itself (``egl``, or ``osmesa`` where EGL is missing).
    :class:`FrameRenderer` refuses a window-system backend (GLFW) when there is no
    ``DISPLAY``, with that advice, instead of failing inside GLFW.

Time resampling
    The video plays the run in real time at ``fps`` frames per second: frame ``k``
    is at ``t_k = times[0] + k / fps`` for ``k = 0 .. floor(duration * fps)``
    (both ends of the run included, ``floor(duration * fps) + 1`` frames) and
    shows the sample nearest to ``t_k`` (the earlier one on a tie); the time
    stamp is that sample's time. With ``max_frames`` smaller than that count the
    frames are spread evenly over the whole run instead, and the video plays
    faster than real time (:attr:`AnimationInfo.playback_speed`).

Output
    By the suffix of ``out``: ``.mp4`` (H.264), ``.webm`` (VP9) or ``.gif``,
    encoded by the ffmpeg binary of the ``imageio-ffmpeg`` wheel, written to a
    temporary file in the same folder and moved into place (``os.replace``): see
    :mod:`crossval.core.animate_video`.

The caller's ``MjModel`` is never modified. Hidden geoms (``hide_geoms``) are
made invisible in a private copy used for drawing only (alpha 0, which
``mjv_updateScene`` skips); no physics is computed with that copy.
"""
from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")   # read by mujoco at its first import

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from crossval.core.animate_draw import (  # noqa: E402
    Camera, Lines, draw_outline, draw_polylines, ghost_geoms, overlay_text, set_camera)
from crossval.core.animate_video import frame_samples, video_format, write_png, write_video  # noqa: E402
from crossval.core.errors import UsageError  # noqa: E402

__all__ = ["AnimationInfo", "FrameRenderer", "frame_samples", "gl_backend", "render_animation"]

#: the smallest frame [pixel] in which the view, its text and the difference strip can be read
MIN_WIDTH, MIN_HEIGHT = 240, 180


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`render_animation` wrote.

    Attributes
    ----------
    path : Path
        The video file.
    n_frames : int
        Frames in the video.
    fps : float
        Frame rate of the video [1/s].
    width, height : int
        Frame size [pixel].
    render_seconds_per_frame : float
        Wall time per frame of the scene update, OpenGL render and text overlay [s].
    encode_seconds : float
        Wall time spent in the encoder, in total [s].
    file_size_bytes : int
        Size of the written file [byte].
    playback_speed : float
        Simulated seconds per second of video (1 unless ``max_frames`` applied).
    gl_backend : str
        MuJoCo's OpenGL platform module (``mujoco.egl``, ``mujoco.osmesa``, ...).
    encoder : str
        ffmpeg codec used.
    """

    path: Path
    n_frames: int
    fps: float
    width: int
    height: int
    render_seconds_per_frame: float
    encode_seconds: float
    file_size_bytes: int
    playback_speed: float
    gl_backend: str
    encoder: str


def gl_backend() -> str:
    """Module of the OpenGL context class MuJoCo chose at import (e.g. ``mujoco.egl``)."""
    cls = getattr(mujoco, "GLContext", None)
    return "none" if cls is None else cls.__module__


class FrameRenderer:
    """Draws frames of a twin and its analytic ghost; one OpenGL context, reused.

    Parameters
    ----------
    model : mujoco.MjModel
        Compiled model of the twin (not modified).
    width, height : int
        Frame size [pixel]; at most the model's offscreen buffer
        (``<visual><global offwidth offheight>``, 640 x 480 by default).
    camera : dict, callable or None
        ``{"lookat": (3,) [m], "distance": [m], "azimuth": [deg], "elevation": [deg]}``;
        or a function of the twin's ``qpos`` returning such a dict (a camera that
        tracks the robot); or None for MuJoCo's default free camera of the model.
    hide_geom_groups : sequence of int
        Geom groups not drawn (MuJoCo's default visibility otherwise: groups 0-2).
    hide_geoms : sequence of int or str
        Geoms (ids or names) not drawn, whatever their group.
    extra_lines : sequence of (N, 3) arrays, callable or None
        Polylines in world coordinates [m] drawn as lines; or a function of an
        ``MjData`` whose kinematics are current, returning them (called for the
        twin, e.g. :func:`crossval.core.animate_draw.attached_polylines`; the scene is sized
        for the segment count it returns at the model's ``qpos0``).
    ghost_rgba : (4,) floats in [0, 1]
        Colour of the ghost's outline (opaque; the alpha is the tint of its inside, 0: none).
    line_rgba : (4,) floats in [0, 1]
        Colour of the twin's extra lines.
    line_width : float
        Width of the extra lines [pixel].
    """

    def __init__(self, model: mujoco.MjModel, *, width: int = 480, height: int = 360,
                 camera: Camera = None, hide_geom_groups: Sequence[int] = (),
                 hide_geoms: Sequence[int | str] = (), extra_lines: Lines = None,
                 ghost_rgba: Sequence[float] = (1.0, 0.45, 0.0, 0.0),
                 ghost_bodies: Sequence[int | str] | None = None,
                 line_rgba: Sequence[float] = (0.95, 0.6, 0.1, 1.0),
                 line_width: float = 2.0):
        if gl_backend() == "mujoco.glfw" and not os.environ.get("DISPLAY"):
            raise UsageError("MuJoCo chose GLFW (MUJOCO_GL unset when mujoco was first "
                             "imported) and there is no DISPLAY: set MUJOCO_GL=egl "
                             "(or osmesa) in the environment")
        self.ghost_rgba = _rgba(ghost_rgba, "ghost_rgba")
        self.ghost_bodies = None if ghost_bodies is None else {
            int(b) if not isinstance(b, str) else model.body(b).id for b in ghost_bodies}
        self.line_rgba = _rgba(line_rgba, "line_rgba")
        self.line_width = float(line_width)
        self.model = model
        self.draw_model = self._without(model, hide_geoms)
        self.camera = camera
        self.extra_lines = extra_lines
        self.option = mujoco.MjvOption()
        for g in hide_geom_groups:
            if not 0 <= int(g) < mujoco.mjNGROUP:
                raise ValueError(f"hide_geom_groups: {g} is not a geom group "
                                 f"0..{mujoco.mjNGROUP - 1}")
            self.option.geomgroup[int(g)] = 0
        self.twin = mujoco.MjData(self.draw_model)
        self.ghost = mujoco.MjData(self.draw_model)
        n_lines = self._count_segments()
        self.renderer = mujoco.Renderer(self.draw_model, height=height, width=width,
                                        max_geom=2 * model.ngeom + 2 * n_lines + 64)
        self.mjv_camera = mujoco.MjvCamera()
        self.text_box: tuple[int, int, int, int] | None = None
        #: outline width [pixel]: 2 at 360 pixels high, more for larger frames
        self.outline_px = max(2, int(round(height / 180)))

    @staticmethod
    def _without(model: mujoco.MjModel, hide_geoms: Sequence[int | str]) -> mujoco.MjModel:
        if not len(hide_geoms):
            return model
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) if isinstance(g, str)
               else int(g) for g in hide_geoms]
        bad = [g for g, i in zip(hide_geoms, ids) if not 0 <= i < model.ngeom]
        if bad:
            raise ValueError(f"hide_geoms: no such geom {bad[:5]}")
        drawn = copy.copy(model)          # private drawing copy (mj_copyModel)
        drawn.geom_rgba[ids, 3] = 0.0     # alpha 0: skipped by mjv_updateScene
        return drawn

    def _count_segments(self) -> int:
        lines = self.extra_lines
        if lines is None:
            return 0
        if callable(lines):
            mujoco.mj_kinematics(self.draw_model, self.twin)
            lines = lines(self.twin)
        return sum(max(len(p) - 1, 0) for p in lines)

    def render(self, twin_qpos: np.ndarray, ghost_qpos: np.ndarray | None = None,
               text: Sequence[str] = ()) -> np.ndarray:
        """One frame, ``(height, width, 3)`` uint8 RGB.

        Parameters
        ----------
        twin_qpos, ghost_qpos : (nq,) arrays
            Generalised positions of the twin and of the ghost (None: no ghost).
        text : sequence of str
            Lines written in the overlay box (none: no box).
        """
        m, scn = self.draw_model, self.renderer.scene
        self.twin.qpos[:] = twin_qpos
        mujoco.mj_kinematics(m, self.twin)
        mujoco.mj_comPos(m, self.twin)
        mujoco.mj_camlight(m, self.twin)
        if m.ntendon:
            mujoco.mj_tendon(m, self.twin)
        cam = self.camera(np.asarray(twin_qpos)) if callable(self.camera) else self.camera
        set_camera(self.mjv_camera, m, cam)
        mujoco.mjv_updateScene(m, self.twin, self.option, None, self.mjv_camera,
                               int(mujoco.mjtCatBit.mjCAT_ALL), scn)
        self._lines(self.twin, self.line_rgba)
        rgb = self.renderer.render()
        if ghost_qpos is not None:
            draw_outline(rgb, self.ghost_mask(ghost_qpos), self.ghost_rgba, self.outline_px,
                         float(self.ghost_rgba[3]))
        if text:
            rgb, self.text_box = overlay_text(rgb, text)
        return rgb

    def ghost_mask(self, ghost_qpos: np.ndarray) -> np.ndarray:
        """The pixels the ghost's bodies cover, seen by the current camera ((H, W) bool).

        The scene of the last :meth:`render` is emptied of geoms and given the ghost's alone,
        then rendered in MuJoCo's segmentation mode (one id per geom, -1 the background).
        """
        m, scn = self.draw_model, self.renderer.scene
        self.ghost.qpos[:] = ghost_qpos
        mujoco.mj_kinematics(m, self.ghost)
        scn.ngeom = 0
        ghost_geoms(m, self.ghost, self.option, scn, self.ghost_rgba, self.ghost_bodies)
        self.renderer.enable_segmentation_rendering()
        try:
            seg = self.renderer.render()
        finally:
            self.renderer.disable_segmentation_rendering()
        return seg[..., 0] >= 0

    def _lines(self, data: mujoco.MjData, rgba: np.ndarray) -> None:
        lines = self.extra_lines
        if lines is None:
            return
        if callable(lines):
            lines = lines(data)
        draw_polylines(self.renderer.scene, lines, rgba, self.line_width)

    def close(self) -> None:
        """Frees the OpenGL context."""
        self.renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def render_animation(model: mujoco.MjModel, times: np.ndarray, twin_qpos: np.ndarray,
                     ghost_qpos: np.ndarray, out: Path, *, difference: np.ndarray | None = None,
                     difference_label: str = "difference", fps: float = 30, width: int = 480,
                     height: int = 360, camera: Camera = None,
                     hide_geom_groups: Sequence[int] = (), hide_geoms: Sequence[int | str] = (),
                     extra_lines: Lines = None,
                     ghost_rgba: Sequence[float] = (1.0, 0.45, 0.0, 0.0),
                     ghost_bodies: Sequence[int | str] | None = None,
                     line_rgba: Sequence[float] = (0.95, 0.6, 0.1, 1.0),
                     max_frames: int | None = None, strip: bool = True,
                     poster: Path | None = None) -> AnimationInfo:
    """Writes a video of the twin (solid) and the analytic trajectory (ghost, outlined).

    Parameters
    ----------
    model : mujoco.MjModel
        Compiled twin model; both ``qpos`` series are of this model.
    times : (T,) array
        Strictly increasing sample times [s].
    twin_qpos, ghost_qpos : (T, nq) arrays
        MuJoCo twin's ``qpos``, and the analytic state mapped into the same model.
    out : Path
        Output file; ``.mp4``, ``.webm`` or ``.gif``.
    difference : (T,) array or None
        Twin-analytic difference written on each frame (units in ``difference_label``).
    difference_label : str
        Its name and unit, e.g. ``"ball position error [m]"``.
    fps, width, height, camera, hide_geom_groups, hide_geoms, extra_lines, ghost_rgba, line_rgba
    ghost_bodies : sequence of body ids or names, optional
        Draw the ghost of these bodies only (default: every moving body).
        See :class:`FrameRenderer`; ``fps`` [1/s], sizes [pixel] (even for mp4/webm).
    max_frames : int or None
        Cap on the frame count (the video then plays faster than real time).
    strip : bool
        With a ``difference``: plot it against time under the view, with a marker at the
        frame's time (the frame keeps ``width`` x ``height``; it must be at least
        :data:`MIN_WIDTH` x :data:`MIN_HEIGHT`).
    poster : Path or None
        Also write the first frame there as a PNG (the video's poster image).

    Returns
    -------
    AnimationInfo
    """
    from crossval.core.animate_strip import DifferenceStrip, strip_height
    from crossval.core.atomic import check_writable_file

    out = Path(out)
    fmt = video_format(out, width, height)
    t = np.asarray(times, dtype=float)
    twin, ghost = (_series(q, len(t), model.nq, name) for q, name in
                   ((twin_qpos, "twin_qpos"), (ghost_qpos, "ghost_qpos")))
    diff = None if difference is None else _series(difference, len(t), None, "difference")
    strip = strip and diff is not None
    if strip and (width < MIN_WIDTH or height < MIN_HEIGHT):
        raise UsageError(f"{out}: a {width} x {height} frame is too small for the view, its text and the "
                         f"difference strip: at least {MIN_WIDTH} x {MIN_HEIGHT} pixels")
    if poster is not None:
        check_writable_file(Path(poster))
    index, speed = frame_samples(t, fps, max_frames)
    view_h = height - (strip_height(height) if strip else 0)
    band = DifferenceStrip(t, diff, width, height - view_h, difference_label) if strip else None
    with FrameRenderer(model, width=width, height=view_h, camera=camera,
                       hide_geom_groups=hide_geom_groups, hide_geoms=hide_geoms,
                       extra_lines=extra_lines, ghost_rgba=ghost_rgba, line_rgba=line_rgba,
                       ghost_bodies=ghost_bodies) as fr:
        def frame(k: int, i: int) -> np.ndarray:
            rgb = fr.render(twin[i], ghost[i], _text(t[i], diff, i, difference_label, speed))
            rgb = rgb if band is None else np.vstack([rgb, band.at(t[i])])
            if k == 0 and poster is not None:
                write_png(rgb, Path(poster))
            return rgb

        frames = (frame(k, i) for k, i in enumerate(index))
        render_s, encode_s = write_video(frames, out, fps, (width, height), fmt)
    return AnimationInfo(path=out, n_frames=len(index), fps=float(fps), width=width,
                         height=height, render_seconds_per_frame=render_s / len(index),
                         encode_seconds=encode_s, file_size_bytes=out.stat().st_size,
                         playback_speed=speed, gl_backend=gl_backend(), encoder=fmt["codec"])


def speed_text(speed: float) -> str:
    """``real time`` or ``2× real time`` (simulated seconds per second of video)."""
    return "real time" if speed == 1.0 else f"{speed:.3g}× real time"


def _text(t: float, diff: np.ndarray | None, i: int, label: str, speed: float) -> list[str]:
    lines = [f"t = {t:.3f} s  ({speed_text(speed)})"]
    if diff is not None:
        lines.append(f"{label} = {diff[i]:.3g}")
    lines.append("solid: MuJoCo twin; outline: analytic model")
    return lines


def _series(x: Any, n: int, width: int | None, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    shape = (n,) if width is None else (n, width)
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if width is not None and not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: contains NaN or inf")
    return a


def _rgba(x: Sequence[float], name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float32)
    if a.shape != (4,) or np.any(a < 0) or np.any(a > 1):
        raise ValueError(f"{name}: need 4 values in [0, 1], got {x}")
    return a
