"""Animation renderer (crossval.core.animate) on a tiny MJCF: a ball rolling on a plane."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from crossval.core.animate import FrameRenderer, frame_samples, render_animation  # before mujoco
from crossval.core.animate_draw import attached_polylines, body_capsules, capsule_polylines
from crossval.core.errors import UsageError

import mujoco  # noqa: E402

RADIUS = 0.05
BALL_XML = f"""
<mujoco>
  <worldbody>
    <light pos="0 0 2" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.6 0.6 0.6 1"/>
    <body name="ball" pos="0 0 {RADIUS}">
      <freejoint/>
      <geom name="ball" type="sphere" size="{RADIUS}" rgba="0.9 0.1 0.1 1"/>
    </body>
  </worldbody>
</mujoco>"""
# A body carrying a closed square of four capsules (a chain like the butterfly's plate edge).
SQUARE_XML = """
<mujoco>
  <worldbody>
    <body name="plate" pos="0.1 0 0.2" euler="0 0 1.5707963267948966">
      <joint name="hinge" type="hinge" axis="0 0 1"/>
      <geom name="e0" type="capsule" size="0.01" fromto="0 0 0  0.2 0 0" rgba="0 1 0 1"/>
      <geom name="e1" type="capsule" size="0.01" fromto="0.2 0 0  0.2 0.2 0" rgba="0 1 0 1"/>
      <geom name="e2" type="capsule" size="0.01" fromto="0.2 0.2 0  0 0.2 0" rgba="0 1 0 1"/>
      <geom name="e3" type="capsule" size="0.01" fromto="0 0.2 0  0 0 0" rgba="0 1 0 1"/>
      <geom name="hub" type="sphere" size="0.03" rgba="1 0 1 1"/>
    </body>
  </worldbody>
</mujoco>"""
CAMERA = {"lookat": [0.0, 0.0, RADIUS], "distance": 0.8, "azimuth": 90.0, "elevation": -20.0}
W, H = 96, 72   # small frames: the whole module runs in a few seconds


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(BALL_XML)


@pytest.fixture(scope="module")
def renderer(model):
    with FrameRenderer(model, width=W, height=H, camera=CAMERA) as fr:
        yield fr


def rolling(x: np.ndarray) -> np.ndarray:
    """Free-joint qpos of the ball rolling without slip to positions ``x`` [m] along +x."""
    a = x / RADIUS                           # rolling along +x turns the ball about +y
    q = np.zeros((len(x), 7))
    q[:, 0], q[:, 2] = x, RADIUS
    q[:, 3], q[:, 5] = np.cos(a / 2), np.sin(a / 2)
    return q


def red(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the (shaded) red ball (channels as int: 2 * uint8 would wrap)."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 60) & (r > 2 * g) & (r > 2 * b)


def grow(mask: np.ndarray, n: int = 1) -> np.ndarray:
    """``mask`` dilated by ``n`` pixels (8-neighbourhood): room for anti-aliased edges."""
    out = mask.copy()
    for _ in range(n):
        m = out.copy()
        m[1:] |= out[:-1]; m[:-1] |= out[1:]; m[:, 1:] |= out[:, :-1]; m[:, :-1] |= out[:, 1:]
        m[1:, 1:] |= out[:-1, :-1]; m[:-1, :-1] |= out[1:, 1:]
        m[1:, :-1] |= out[:-1, 1:]; m[:-1, 1:] |= out[1:, :-1]
        out = m
    return out


def changed(a: np.ndarray, b: np.ndarray, level: int = 12) -> np.ndarray:
    """Pixels whose colour differs by more than ``level`` (of 255) in some channel."""
    return np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > level


def decode_mp4(path, width: int = W, height: int = H) -> np.ndarray:
    """All frames of a video, decoded by the ffmpeg binary of imageio-ffmpeg."""
    import imageio_ffmpeg
    raw = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path),
                          "-f", "rawvideo", "-pix_fmt", "rgb24", "-"],
                         capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, height, width, 3)


def test_frame_samples_nearest_and_count():
    idx, speed = frame_samples(np.array([0.0, 0.045, 0.07, 0.1]), fps=20)
    assert idx.tolist() == [0, 1, 3] and speed == 1.0      # frames at 0, 0.05, 0.1 s
    t = np.linspace(0.0, 2.0, 2001)                         # t[-1] == 2 s up to rounding
    assert len(frame_samples(t, fps=30)[0]) == 61
    assert len(frame_samples(t[:-1], fps=30)[0]) == 60      # 1.998 s: the 2 s frame is past the end
    idx, speed = frame_samples(t, fps=30, max_frames=5)
    assert idx.tolist() == [0, 500, 1000, 1500, 2000] and speed == pytest.approx(15.0)
    with pytest.raises(ValueError):
        frame_samples(np.array([0.0, 0.1, 0.1]), fps=30)


def test_frames_not_blank_and_ball_visible(renderer):
    q = rolling(np.array([0.0]))[0]
    rgb = renderer.render(q)
    assert rgb.shape == (H, W, 3) and rgb.dtype == np.uint8
    assert rgb.std() > 10
    ball = red(rgb)
    ys, xs = np.nonzero(ball)
    assert ball.sum() > 50
    assert abs(xs.mean() - W / 2) < 4                       # the camera looks at the ball


def ghostly(rgb: np.ndarray, rgba=(1.0, 0.45, 0.0)) -> np.ndarray:
    """Pixels of the ghost's outline colour (the default orange), within a few grey levels."""
    target = np.round(np.asarray(rgba) * 255).astype(int)
    return np.abs(rgb.astype(int) - target).max(axis=-1) <= 3


def test_ghost_outline_on_twin_when_identical_and_apart_when_not(renderer):
    """The ghost is an outline painted over the frame: where it coincides with the twin, its colour
    rings the twin's silhouette (no depth fight of two coincident solids); apart, it is off the twin."""
    q = rolling(np.array([0.0, 0.15]))
    alone = renderer.render(q[0]).copy()
    same = renderer.render(q[0], q[0]).copy()
    apart = renderer.render(q[0], q[1])
    ball = red(alone)
    ring = ghostly(same)
    assert ring.sum() > 20 and not ghostly(alone).any()
    assert not (ring & ~grow(ball, 3)).any()                 # on the twin's silhouette...
    assert (ring & grow(ball, 1) & ~grow(~ball, 2)).sum() < 0.2 * ring.sum()   # ...not inside it
    assert not (changed(alone, same) & ~ring).any()          # nothing else is touched
    assert (red(same) | ring).sum() >= ball.sum()            # the twin is still drawn
    off = ghostly(apart) & ~grow(ball, 2)
    assert off.sum() > 20                                    # a separate ghost's outline...
    assert np.nonzero(off)[1].mean() > np.nonzero(ball)[1].mean() + 5   # ...on the +x side


def test_overlay_text_in_its_box(renderer):
    q = rolling(np.array([0.0]))[0]
    a = renderer.render(q, q, ["t = 0.000 s", "err = 1e-06"]).copy()
    box_a = renderer.text_box
    b = renderer.render(q, q, ["t = 0.500 s", "err = 1e-06"])
    x0, y0, x1, y1 = renderer.text_box
    assert box_a == renderer.text_box and x1 - x0 > 20
    diff = changed(a, b)
    assert diff.sum() > 5
    inside = np.zeros_like(diff)
    inside[y0:y1, x0:x1] = True
    assert not (diff & ~inside).any()


def test_animation_file_frames_and_content(model, tmp_path):
    times = np.linspace(0.0, 1.0, 201)
    twin = rolling(0.2 * times)
    ghost = rolling(0.2 * times + 0.1 * times ** 2)
    out = tmp_path / "roll.mp4"
    info = render_animation(model, times, twin, ghost, out, difference=0.1 * times ** 2,
                            difference_label="x error [m]", fps=20, width=W, height=H,
                            camera=CAMERA, strip=False)
    assert info.n_frames == 21 and info.playback_speed == 1.0   # floor(1.0 s * 20 /s) + 1
    assert info.file_size_bytes == out.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["roll.mp4"]   # no temporary left
    frames = decode_mp4(out)
    assert len(frames) == 21
    with FrameRenderer(model, width=W, height=H, camera=CAMERA) as fr:
        first = fr.render(twin[0], ghost[0], ["t = 0.000 s  (real time)", "x error [m] = 0",
                                              "solid: MuJoCo twin; outline: analytic model"])
    # H.264 at crf 18 is lossy: 6 of 255 grey levels mean error is generous for it and far
    # below the difference between two unrelated frames of this scene.
    assert np.abs(frames[0].astype(int) - first).mean() < 6
    assert changed(frames[0], frames[-1]).any()


def test_difference_strip_and_poster(model, tmp_path):
    """Under the view, the difference against time with a marker that moves with the frame's time;
    the poster is the first frame, the ghost's outline visible on the twin; the speed is said."""
    from PIL import Image
    from crossval.core.animate_strip import strip_height
    w, h = 240, 180
    times = np.linspace(0.0, 1.0, 201)
    q = rolling(0.2 * times)
    out, poster = tmp_path / "roll.mp4", tmp_path / "roll_poster.png"
    info = render_animation(model, times, q, q, out, difference=1e-6 * (1 + times), difference_label="x [m]",
                            fps=10, width=w, height=h, camera=CAMERA, max_frames=6, poster=poster)
    frames = decode_mp4(out, w, h)
    assert len(frames) == info.n_frames == 6 and info.playback_speed == pytest.approx(2.0)
    with Image.open(poster) as im:
        first = np.asarray(im.convert("RGB"))
    assert first.shape == (h, w, 3) and np.abs(frames[0].astype(int) - first).mean() < 6
    s = strip_height(h)
    view = first[:h - s]
    assert ghostly(view).sum() > 20 and (ghostly(view) & grow(red(view), 3)).sum() == ghostly(view).sum()
    def marker_x(f):
        band = f[h - s:].astype(int)
        cols = ((band[..., 0] > 150) & (band[..., 1] < 90) & (band[..., 2] < 90)).sum(axis=0)
        return int(np.argmax(cols))
    xs = [marker_x(f) for f in frames]
    assert xs == sorted(xs) and xs[-1] - xs[0] > w / 2       # the marker runs along the strip
    assert not changed(frames[0][h - s:], frames[-1][h - s:]).all()   # the plot itself stays
    with FrameRenderer(model, width=w, height=h - s, camera=CAMERA) as fr:
        fr.render(q[0], q[0], ["t = 0.000 s  (2× real time)"])
        assert fr.text_box[2] > 60


def test_gif_and_max_frames(model, tmp_path):
    import imageio.v3 as iio
    times = np.linspace(0.0, 2.0, 101)
    q = rolling(0.1 * times)
    info = render_animation(model, times, q, q, tmp_path / "a.gif", fps=10, width=W, height=H,
                            camera=CAMERA, max_frames=4)
    assert info.n_frames == 4 and info.playback_speed == pytest.approx(2.0 * 10 / 3)
    assert iio.imread(tmp_path / "a.gif", index=None).shape[:3] == (4, H, W)


def test_failed_render_keeps_previous_file(model, tmp_path):
    out = tmp_path / "keep.mp4"
    out.write_bytes(b"previous")
    calls = []

    def lines(data):
        calls.append(1)
        if len(calls) > 4:
            raise RuntimeError("boom")
        return [np.array([[0.0, 0.0, 0.01], [0.1, 0.0, 0.01]])]

    times = np.linspace(0.0, 1.0, 11)
    with pytest.raises(RuntimeError, match="boom"):
        render_animation(model, times, rolling(times), rolling(times), out, fps=10, width=W,
                         height=H, camera=CAMERA, extra_lines=lines)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.mp4"]


def test_bad_requests(model, tmp_path):
    t = np.linspace(0.0, 1.0, 5)
    q = rolling(t)
    with pytest.raises(UsageError, match="format"):
        render_animation(model, t, q, q, tmp_path / "a.avi", width=W, height=H)
    with pytest.raises(UsageError, match="even"):
        render_animation(model, t, q, q, tmp_path / "a.mp4", width=W + 1, height=H)
    with pytest.raises(ValueError, match="ghost_qpos"):
        render_animation(model, t, q, q[:-1], tmp_path / "a.mp4", width=W, height=H)
    with pytest.raises(ValueError, match="camera"):
        render_animation(model, t, q, q, tmp_path / "a.mp4", width=W, height=H,
                         camera={"lookat": [0, 0, 0], "distance": 1.0})
    with pytest.raises(UsageError, match="too small"):                  # no room for the strip
        render_animation(model, t, q, q, tmp_path / "a.mp4", width=W, height=H, difference=t)
    assert list(tmp_path.iterdir()) == []


def test_capsule_outline_and_hidden_capsules():
    m = mujoco.MjModel.from_xml_string(SQUARE_XML)
    (square,) = capsule_polylines(m, "plate")
    corners = np.array([[0, 0, 0], [0.2, 0, 0], [0.2, 0.2, 0], [0, 0.2, 0]])
    assert len(square) == 5 and np.allclose(square[0], square[-1])       # closed
    # the same four corners in cyclic order, whichever the start and direction
    found = [int(np.argmin(np.linalg.norm(corners - p, axis=1))) for p in square[:4]]
    assert sorted(found) == [0, 1, 2, 3]
    assert np.allclose(square[:4], corners[found], atol=1e-12)
    d = mujoco.MjData(m)
    d.qpos[0] = 0.3
    mujoco.mj_kinematics(m, d)
    world = attached_polylines(m, "plate", [square])(d)[0]
    b = m.body("plate").id
    assert np.allclose(world, d.xpos[b] + square @ d.xmat[b].reshape(3, 3).T)
    assert np.allclose(world[0], d.xpos[b])                 # the body origin is a corner
    ids = body_capsules(m, "plate")
    assert [m.geom(i).name for i in ids] == ["e0", "e1", "e2", "e3"]
    view = {"lookat": [0.1, 0.1, 0.2], "distance": 0.9, "azimuth": 90.0, "elevation": -89.0}
    with FrameRenderer(m, width=W, height=H, camera=view) as shown:
        full = shown.render(d.qpos)
    with FrameRenderer(m, width=W, height=H, camera=view, hide_geoms=ids,
                       extra_lines=attached_polylines(m, "plate", [square])) as hidden:
        thin = hidden.render(d.qpos)
    def green(rgb):
        r, g, b = (rgb[..., i].astype(int) for i in range(3))
        return (g > 60) & (g > 2 * r) & (g > 2 * b)

    def magenta(rgb):
        r, g, b = (rgb[..., i].astype(int) for i in range(3))
        return (r > 60) & (b > 60) & (g < r / 3)

    assert green(full).sum() > 30 and green(thin).sum() == 0   # capsules hidden
    assert magenta(thin).sum() > 10                          # the hub is still drawn
    outline = (thin.max(axis=-1) > 40) & ~grow(magenta(thin), 1)
    assert outline.sum() > 20                               # the line outline is drawn...
    assert not (outline & ~grow(green(full), 2)).any()      # ...where the capsules were
    assert m.geom_rgba[ids[0], 3] == 1.0                    # the caller's model is untouched
