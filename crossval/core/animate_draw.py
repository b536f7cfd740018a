"""Drawing pieces of :mod:`crossval.core.animate`: camera, ghost geoms and outline, lines, overlay text.

Also the helpers a system needs to set up its animation: a camera that tracks a
body, and outlines attached to a body (e.g. the butterfly's plate edges, read
from the compiled capsule chain, drawn as light lines in place of the 3860
capsules whose rendering dominates the frame time).

Like :mod:`crossval.core.animate`, this module sets ``MUJOCO_GL=egl`` before
importing ``mujoco`` if the variable is unset (see the notes there).
"""
from __future__ import annotations

import functools
import os
from typing import Any, Callable, Mapping, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")   # read by mujoco at its first import

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

CameraView = Mapping[str, Any]
Camera = CameraView | Callable[[np.ndarray], CameraView] | None
Polylines = Sequence[np.ndarray]
Lines = Polylines | Callable[[mujoco.MjData], Polylines] | None

_CAMERA_KEYS = frozenset({"lookat", "distance", "azimuth", "elevation"})
_NO_PERTURB = mujoco.MjvPerturb()
_ZERO3 = np.zeros(3)
_EYE9 = np.eye(3).ravel()


def set_camera(cam: mujoco.MjvCamera, model: mujoco.MjModel, view: CameraView | None) -> None:
    """Sets a free camera from ``view``, or MuJoCo's default free camera if None.

    Parameters
    ----------
    cam : mujoco.MjvCamera
        Camera to set (in place).
    model : mujoco.MjModel
        Model, for the default camera (its ``stat.center`` and ``stat.extent``).
    view : dict or None
        ``lookat`` (3,) [m], ``distance`` [m], ``azimuth`` [deg], ``elevation`` [deg].
    """
    if view is None:
        mujoco.mjv_defaultFreeCamera(model, cam)
        return
    if set(view) != _CAMERA_KEYS:
        raise ValueError(f"camera: need exactly the keys {sorted(_CAMERA_KEYS)}, "
                         f"got {sorted(view)}")
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = np.asarray(view["lookat"], dtype=float)
    cam.distance = float(view["distance"])
    cam.azimuth = float(view["azimuth"])
    cam.elevation = float(view["elevation"])


def ghost_geoms(model: mujoco.MjModel, data: mujoco.MjData, option: mujoco.MjvOption,
                scn: mujoco.MjvScene, rgba: np.ndarray, bodies: set[int] | None = None) -> int:
    """Adds the moving geoms at ``data``'s pose to ``scn`` in one colour.

    Only ``mjCAT_DYNAMIC`` (the world and bodies welded to it are left out). The added
    geoms lose material and texture, cast no shadow and take ``rgba``; with ``bodies``,
    the geoms of other bodies are removed from the drawing (type ``mjGEOM_NONE``, which
    neither the colour nor the segmentation pass draws). ``data``'s kinematics must be
    current. Returns the count added.
    """
    n0 = scn.ngeom
    mujoco.mjv_addGeoms(model, data, option, _NO_PERTURB, int(mujoco.mjtCatBit.mjCAT_DYNAMIC), scn)
    none = int(mujoco.mjtGeom.mjGEOM_NONE)
    for g in scn.geoms[n0:scn.ngeom]:
        g.rgba[:] = rgba
        if bodies is not None and (g.objtype != int(mujoco.mjtObj.mjOBJ_GEOM)
                                   or model.geom_bodyid[g.objid] not in bodies):
            g.type = none
        g.matid = -1
        g.transparent = int(rgba[3] < 1)
        g.castshadow = 0
    return scn.ngeom - n0


def _shifted(mask: np.ndarray, dy: int, dx: int) -> np.ndarray:
    """``mask`` moved by (dy, dx) pixels, False where it enters from outside."""
    out = np.zeros_like(mask)
    h, w = mask.shape
    out[max(dy, 0):h + min(dy, 0), max(dx, 0):w + min(dx, 0)] = \
        mask[max(-dy, 0):h + min(-dy, 0), max(-dx, 0):w + min(-dx, 0)]
    return out


def silhouette_edge(mask: np.ndarray, thickness: int) -> np.ndarray:
    """The boundary of ``mask`` (its pixels with a neighbour outside it, and the image border), grown
    to ``thickness`` pixels on both sides."""
    inner = mask.copy()
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        inner &= _shifted(mask, dy, dx)
    edge = mask & ~inner
    for _ in range(max(int(thickness), 1) - 1):
        grown = edge.copy()
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            grown |= _shifted(edge, dy, dx)
        edge = grown
    return edge


def draw_outline(rgb: np.ndarray, mask: np.ndarray, rgba: np.ndarray, thickness: int,
                 fill: float = 0.0) -> np.ndarray:
    """Paints the silhouette of ``mask`` ((H, W) bool) on ``rgb`` in ``rgba``'s colour, opaque, and
    tints its inside by ``fill`` (0: not at all): a 2-D overlay, so it shows wherever the twin is,
    with no depth fight. Returns ``rgb`` (modified in place)."""
    colour = np.round(np.asarray(rgba[:3], float) * 255)
    if fill > 0:
        rgb[mask] = np.round((1 - fill) * rgb[mask] + fill * colour).astype(np.uint8)
    rgb[silhouette_edge(mask, thickness)] = colour.astype(np.uint8)
    return rgb


def floor_grid(xy_min, xy_max, spacing: float, z: float = 1e-3) -> list[np.ndarray]:
    """Polylines of a square grid on the floor [m]: lines every ``spacing`` over the box
    ``xy_min``..``xy_max`` (widened to whole cells), lifted ``z`` above the floor (no depth fight)."""
    lo = np.floor(np.asarray(xy_min, float) / spacing) * spacing
    hi = np.ceil(np.asarray(xy_max, float) / spacing) * spacing
    xs = np.arange(lo[0], hi[0] + spacing / 2, spacing)
    ys = np.arange(lo[1], hi[1] + spacing / 2, spacing)
    return ([np.array([[x, lo[1], z], [x, hi[1], z]]) for x in xs]
            + [np.array([[lo[0], y, z], [hi[0], y, z]]) for y in ys])


def draw_polylines(scn: mujoco.MjvScene, polylines: Polylines, rgba: np.ndarray,
                   width: float) -> None:
    """Appends each segment of ``polylines`` ((N, 3) [m], world frame) as a line geom.

    ``width`` is the line width [pixel].
    """
    need = sum(max(len(p) - 1, 0) for p in polylines)
    if scn.ngeom + need > scn.maxgeom:
        raise RuntimeError(f"scene full: {scn.ngeom} + {need} line segments > {scn.maxgeom} geoms")
    geoms, line = scn.geoms, int(mujoco.mjtGeom.mjGEOM_LINE)
    for pts in polylines:
        p = np.ascontiguousarray(pts, dtype=float)
        for a, b in zip(p[:-1], p[1:]):
            g = geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, line, _ZERO3, _ZERO3, _EYE9, rgba)
            mujoco.mjv_connector(g, line, width, a, b)
            g.category = int(mujoco.mjtCatBit.mjCAT_DECOR)
            g.castshadow = 0
            scn.ngeom += 1


@functools.lru_cache(maxsize=8)
def _font(size: int):
    """DejaVu Sans (shipped with matplotlib: it has ×, Δ and the superscripts), else Pillow's own."""
    from PIL import ImageFont
    try:
        from matplotlib import font_manager
        return ImageFont.truetype(font_manager.findfont("DejaVu Sans", fallback_to_default=False), size)
    except (ImportError, OSError, ValueError):
        return ImageFont.load_default(size=size)


def overlay_text(rgb: np.ndarray, lines: Sequence[str], *, font_px: int | None = None
                 ) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Writes ``lines`` in a dark translucent box at the top left of ``rgb``.

    Parameters
    ----------
    rgb : (H, W, 3) uint8 array
        Frame, modified in place.
    lines : sequence of str
        Text lines.
    font_px : int or None
        Font size [pixel]; None: ``max(9, H // 26)``.

    Returns
    -------
    rgb : (H, W, 3) uint8 array
        The same array.
    box : (x0, y0, x1, y1)
        Pixel box of the overlay (x1, y1 exclusive).
    """
    from PIL import Image, ImageDraw

    h, w = rgb.shape[:2]
    font = _font(int(font_px or max(9, h // 26)))
    pad = max(2, h // 90)
    text = "\n".join(lines)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    _, _, tw, th = probe.multiline_textbbox((0, 0), text, font=font)
    x1, y1 = min(w, tw + 4 * pad), min(h, th + 4 * pad)
    crop = Image.fromarray(rgb[:y1, :x1])
    draw = ImageDraw.Draw(crop, "RGBA")
    draw.rectangle((pad, pad, x1 - 1, y1 - 1), fill=(0, 0, 0, 150))
    draw.multiline_text((2 * pad, 2 * pad), text, font=font, fill=(255, 255, 255, 255))
    rgb[:y1, :x1] = np.asarray(crop)
    return rgb, (pad, pad, x1, y1)


def _body_id(model: mujoco.MjModel, body: int | str) -> int:
    b = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body) if isinstance(body, str)
         else int(body))
    if not 0 <= b < model.nbody:
        raise ValueError(f"no body {body!r} in the model")
    return b


def body_capsules(model: mujoco.MjModel, body: int | str) -> tuple[int, ...]:
    """Ids of the capsule geoms of ``body`` (in model order), e.g. for ``hide_geoms``."""
    b = _body_id(model, body)
    sel = (model.geom_bodyid == b) & (model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE)
    return tuple(int(i) for i in np.flatnonzero(sel))


def _dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b))


def capsule_polylines(model: mujoco.MjModel, body: int | str, *, stride: int = 1,
                      join_tol: float = 1e-8) -> list[np.ndarray]:
    """Axes of ``body``'s capsule chains as polylines in the body frame [m].

    Consecutive capsules (model order) whose end and start points are within
    ``join_tol`` [m] continue one polyline (1e-8 m: far above the rounding of the
    compiled ``geom_pos``/``geom_quat``, far below a capsule's length); a chain
    whose last end meets its first start is closed. Every ``stride``-th vertex is
    kept (and the last), to draw long chains as fewer lines.
    """
    ids = body_capsules(model, body)
    if not ids:
        raise ValueError(f"body {body!r} has no capsule geoms")
    ends = []
    for i in ids:
        axis = np.empty(9)
        mujoco.mju_quat2Mat(axis, model.geom_quat[i])
        half = axis.reshape(3, 3)[:, 2] * model.geom_size[i, 1]
        ends.append((model.geom_pos[i] - half, model.geom_pos[i] + half))
    chains, current = [], list(ends[0])
    for a, b in ends[1:]:     # the compiled axis sign is arbitrary: join either end
        if len(current) == 2 and min(_dist(a, current[0]), _dist(b, current[0])) <= join_tol:
            current.reverse()
        if _dist(a, current[-1]) <= join_tol:
            current.append(b)
        elif _dist(b, current[-1]) <= join_tol:
            current.append(a)
        else:
            chains.append(current)
            current = [a, b]
    chains.append(current)
    out = []
    for c in chains:
        pts = np.array(c)
        closed = len(pts) > 2 and _dist(pts[-1], pts[0]) <= join_tol
        keep = pts[::max(1, int(stride))]
        if not np.array_equal(keep[-1], pts[-1]):
            keep = np.vstack([keep, pts[-1]])
        if closed:
            keep[-1] = keep[0]
        out.append(keep)
    return out


def attached_polylines(model: mujoco.MjModel, body: int | str, polylines: Polylines
                       ) -> Callable[[mujoco.MjData], list[np.ndarray]]:
    """``extra_lines`` callable: body-frame ``polylines`` [m] moved with ``body``'s pose."""
    b = _body_id(model, body)
    local = [np.asarray(p, dtype=float) for p in polylines]

    def world(data: mujoco.MjData) -> list[np.ndarray]:
        rot = data.xmat[b].reshape(3, 3)
        return [data.xpos[b] + p @ rot.T for p in local]

    return world


def track_body(model: mujoco.MjModel, body: int | str, *, distance: float, azimuth: float,
               elevation: float) -> Callable[[np.ndarray], dict[str, Any]]:
    """``camera`` callable looking at ``body``'s origin in the twin's ``qpos``.

    ``distance`` [m], ``azimuth`` and ``elevation`` [deg] are fixed.
    """
    b = _body_id(model, body)
    data = mujoco.MjData(model)

    def view(qpos: np.ndarray) -> dict[str, Any]:
        data.qpos[:] = qpos
        mujoco.mj_kinematics(model, data)
        return {"lookat": data.xpos[b].copy(), "distance": distance,
                "azimuth": azimuth, "elevation": elevation}

    return view
