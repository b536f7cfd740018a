"""Video files for :mod:`crossval.core.animate`: frame times, frames streamed to ffmpeg, written atomically.

Encoder: the ffmpeg binary shipped in the ``imageio-ffmpeg`` wheel, driven by
``imageio_ffmpeg.write_frames`` (raw RGB frames on a pipe). Format by the
suffix of the output: ``.mp4`` (H.264, yuv420p), ``.webm`` (VP9, yuv420p) or
``.gif`` (one palette computed over the whole video).

The video is written to a temporary file in the output's folder, flushed to
disk and moved into place with ``os.replace``: the output is either the previous
file or the complete new one; on any error (or Ctrl-C) the temporary is removed.
An existing output keeps its permission bits; a new one gets ``0666 & ~umask``.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from crossval.core.atomic import check_writable_file
from crossval.core.errors import UsageError

# Encoder settings by suffix. yuv420p needs even frame sizes (checked); "-crf"
# values: x264's visually near-lossless 18, VP9's recommended 31 for 480p.
FORMATS: dict[str, dict[str, Any]] = {
    ".mp4": dict(codec="libx264", pix_fmt="yuv420p", even=True,
                 output_params=["-crf", "18", "-preset", "veryfast"]),
    ".webm": dict(codec="libvpx-vp9", pix_fmt="yuv420p", even=True,
                  output_params=["-crf", "31", "-b:v", "0", "-deadline", "realtime"]),
    ".gif": dict(codec="gif", pix_fmt="pal8", even=False,
                 output_params=["-filter_complex",
                                "split[a][b];[a]palettegen=stats_mode=full[p];[b][p]paletteuse",
                                "-loop", "0"]),
}


def video_format(out: Path, width: int, height: int) -> dict[str, Any]:
    """Encoder settings for ``out``'s suffix; refuses unknown suffixes, odd yuv420p sizes
    and paths that cannot be written (before any rendering)."""
    fmt = FORMATS.get(out.suffix.lower())
    if fmt is None:
        raise UsageError(f"{out}: unknown video format {out.suffix!r}; "
                         f"use one of {sorted(FORMATS)}")
    if fmt["even"] and (width % 2 or height % 2):
        raise UsageError(f"{out}: {out.suffix} needs an even frame size, got {width} x {height}")
    check_writable_file(out)
    return fmt


def _file_mode(out: Path) -> int:
    """Permission bits for ``out``: its own if it exists, else ``0666 & ~umask``."""
    if out.exists():
        return out.stat().st_mode & 0o777
    umask = os.umask(0o022)       # read the umask (set and restore)
    os.umask(umask)
    return 0o666 & ~umask


def write_video(frames: Iterator[np.ndarray], out: Path, fps: float, size: tuple[int, int],
                fmt: dict[str, Any]) -> tuple[float, float]:
    """Streams ``frames`` ((H, W, 3) uint8) to ``out`` atomically.

    Parameters
    ----------
    frames : iterator of arrays
        The frames, produced lazily (their production time is measured apart).
    out : Path
        Output file (checked by :func:`video_format`).
    fps : float
        Frame rate [1/s].
    size : (width, height)
        Frame size [pixel].
    fmt : dict
        Entry of :data:`FORMATS`.

    Returns
    -------
    produce_s, encode_s : float
        Wall time spent producing the frames, and in the encoder [s].
    """
    import imageio_ffmpeg

    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.tmp-", suffix=out.suffix)
    os.close(fd)
    produce_s = encode_s = 0.0
    try:
        writer = imageio_ffmpeg.write_frames(
            tmp, size, pix_fmt_in="rgb24", pix_fmt_out=fmt["pix_fmt"], fps=fps, quality=None,
            codec=fmt["codec"], macro_block_size=1, ffmpeg_log_level="error",
            output_params=fmt["output_params"])
        writer.send(None)                  # starts ffmpeg
        try:
            for frame in _timed(frames):
                if isinstance(frame, float):
                    produce_s += frame
                    continue
                t0 = time.perf_counter()
                writer.send(np.ascontiguousarray(frame))
                encode_s += time.perf_counter() - t0
        finally:
            t0 = time.perf_counter()
            writer.close()                 # waits for ffmpeg to finish the file
            encode_s += time.perf_counter() - t0
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(out))
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return produce_s, encode_s


def _timed(frames: Iterator[np.ndarray]) -> Iterator[np.ndarray | float]:
    """Yields, for each frame, the seconds taken to produce it, then the frame."""
    it = iter(frames)
    while True:
        t0 = time.perf_counter()
        try:
            frame = next(it)
        except StopIteration:
            return
        yield time.perf_counter() - t0
        yield frame


def frame_samples(times: np.ndarray, fps: float, max_frames: int | None = None
                  ) -> tuple[np.ndarray, float]:
    """Sample index shown by each video frame, and the playback speed.

    Parameters
    ----------
    times : (T,) array
        Strictly increasing sample times [s].
    fps : float
        Video frame rate [1/s].
    max_frames : int or None
        Upper bound on the frame count (>= 2); None: no bound.

    Returns
    -------
    index : (F,) int array
        Nearest sample (earlier on a tie) to each frame time (see the module notes).
    playback_speed : float
        Simulated seconds per second of video.
    """
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or len(t) < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ValueError("times: need a finite, strictly increasing 1-D array")
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    duration = t[-1] - t[0]
    # the relative 1e-12 absorbs rounding in the times: t[-1] = 1.9999999999999998 s
    # at 30 /s is frame 60, not 59.99999999999999
    n = int(np.floor(duration * fps * (1 + 1e-12))) + 1
    frame_t, speed = t[0] + np.arange(n) / fps, 1.0
    if max_frames is not None and n > max_frames:
        if max_frames < 2:
            raise ValueError(f"max_frames must be >= 2, got {max_frames}")
        frame_t = np.linspace(t[0], t[-1], max_frames)
        speed = float(duration * fps / (max_frames - 1))
    if len(t) == 1:
        return np.zeros(len(frame_t), dtype=int), speed
    hi = np.clip(np.searchsorted(t, frame_t), 1, len(t) - 1)
    lo = hi - 1
    return np.where(frame_t - t[lo] <= t[hi] - frame_t, lo, hi), speed


def write_png(rgb: np.ndarray, path: Path) -> None:
    """``rgb`` as a PNG at ``path``, written to a temporary beside it and moved into place."""
    from PIL import Image

    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-", suffix=".png")
    os.close(fd)
    try:
        Image.fromarray(np.ascontiguousarray(rgb)).save(tmp, format="PNG")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
