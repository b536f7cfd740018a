"""The difference-against-time strip under an animation's view, with a marker at the current time.

The strip is drawn once with matplotlib (Agg) at the video's pixel size: the
twin-analytic difference over the whole run (a log axis when it spans more than
a decade and is positive, else linear), its label and unit, the time axis; each
frame copies it and draws a vertical marker at the frame's time and a dot on the
curve (plain array writes: the frame rate is not limited by the strip).
"""
from __future__ import annotations

import numpy as np

from .figures import plt, unicode_log_labels

#: the strip's share of the frame height, and the fewest pixels it needs to be read
FRACTION = 0.3
MIN_HEIGHT = 60
#: marker colour (RGB, 0-255) and half width [pixel]
MARKER = (200, 30, 30)


def strip_height(height: int) -> int:
    """The strip's height [pixel] in a frame ``height`` pixels high (even, for yuv420p)."""
    h = max(int(round(height * FRACTION)), MIN_HEIGHT)
    return h + h % 2


class DifferenceStrip:
    """The difference ``values`` [``label``'s unit] over ``times`` [s], ``width`` x ``height`` pixels.

    Parameters
    ----------
    times : (T,) array
        Sample times [s], increasing.
    values : (T,) array
        The difference at each time (NaN: a gap).
    width, height : int
        Strip size [pixel].
    label : str
        What is drawn, with its unit, e.g. ``"|x MuJoCo - x analytic| [m]"``.
    """

    def __init__(self, times, values, width: int, height: int, label: str):
        t = np.asarray(times, float)
        v = np.asarray(values, float)
        self.t0, self.t1 = float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0
        dpi = 100.0
        fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        ax = fig.add_axes([62 / width, 26 / height, 1 - 72 / width, 1 - 44 / height])
        fin = v[np.isfinite(v)]
        log = bool(fin.size and np.all(fin > 0) and fin.max() > 10 * fin.min())
        ax.plot(t, v, color="k", lw=1.0)
        if log:
            ax.set_yscale("log")
            unicode_log_labels(ax, numticks=4)
        else:
            ax.ticklabel_format(axis="y", style="sci", scilimits=(-2, 3))
            ax.yaxis.get_offset_text().set_fontsize(6)
            ax.locator_params(axis="y", nbins=3)
        ax.set_xlim(self.t0, self.t1)
        ax.tick_params(labelsize=6, pad=1, length=2)
        ax.set_xlabel("time [s]", fontsize=6, labelpad=0)
        ax.set_title(label, fontsize=7, pad=2)
        ax.grid(True, alpha=0.3)
        fig.canvas.draw()
        self.image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        self.height, self.width = self.image.shape[:2]
        to_px = ax.transData.transform
        self._x = lambda tt: to_px((tt, 1.0))[0]
        ys = np.full(len(t), np.nan)
        ok = np.isfinite(v) & ((v > 0) if log else True)
        if ok.any():
            ys[ok] = to_px(np.column_stack([t[ok], v[ok]]))[:, 1]
        self._times, self._ys = t, ys
        box = ax.get_window_extent()
        self.plot_rows = (int(self.height - box.y1), int(self.height - box.y0))
        plt.close(fig)

    def at(self, t: float) -> np.ndarray:
        """The strip with the marker at time ``t`` [s] ((height, width, 3) uint8, a new array)."""
        out = self.image.copy()
        x = int(round(self._x(t)))
        x = min(max(x, 0), self.width - 1)
        top, bottom = self.plot_rows
        out[max(top, 0):min(bottom, self.height), max(x - 1, 0):x + 1] = MARKER
        i = int(np.clip(np.searchsorted(self._times, t), 0, len(self._times) - 1))
        y = self._ys[i]
        if np.isfinite(y):
            r = int(round(self.height - y))
            out[max(r - 2, 0):r + 3, max(x - 2, 0):x + 3] = MARKER
        return out
