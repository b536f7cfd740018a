"""Figures through one helper: the Agg backend, one save rule, one difference panel, one line reducer.

A long line (10,000 samples and more) costs drawing time but shows no more than
the figure's resolution: :func:`reduce_line` keeps, per time bin, the samples
the eye can see (the bin's maximum for a difference on a log scale, its
minimum and maximum for a state curve), so that no peak is lost.
"""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.ticker import LogFormatterSciNotation, LogLocator, NullLocator  # noqa: E402

DPI = 110
#: time bins over a line's span: up to two per pixel column of an 8-inch panel at :data:`DPI`
BINS = 1500


#: the fixed margins of :func:`new_figure` [in]: the figure's edges to the panels (room for tick
#: labels and an axis label on the left and bottom, a title on top), and the gaps between panels
MARGINS = {"left": 0.95, "right": 0.2, "bottom": 0.6, "top": 0.4, "wgap": 1.0, "hgap": 0.9}


def new_figure(rows: int = 1, cols: int = 1, size=(8, 4.5), **margins):
    """A figure and its ``rows`` x ``cols`` axes, with fixed margins.

    Parameters
    ----------
    rows, cols : int
        The grid of panels.
    size : (float, float)
        Figure width and height [in].
    **margins : float
        Overrides of :data:`MARGINS` [in] (``left``, ``right``, ``bottom``, ``top``,
        ``wgap``, ``hgap``), e.g. ``top=0.7`` for a suptitle.

    Notes
    -----
    Fixed margins, not constrained layout: constrained layout measures every
    tick label again before each save, which doubled the cost of a figure
    (measured on the report's figures).  A label that outgrows its margin is
    caught by the layout test (``tests/test_figures.py``).
    """
    m = {**MARGINS, **margins}
    unknown = set(m) - set(MARGINS)
    if unknown:
        raise TypeError(f"new_figure: unknown margins {sorted(unknown)}")
    w, h = size
    aw = (w - m["left"] - m["right"] - (cols - 1) * m["wgap"]) / cols     # one panel's width [in]
    ah = (h - m["bottom"] - m["top"] - (rows - 1) * m["hgap"]) / rows
    if aw <= 0 or ah <= 0:
        raise ValueError(f"new_figure: margins leave no room for {rows} x {cols} panels in {size} in")
    grid = dict(left=m["left"] / w, right=1 - m["right"] / w, bottom=m["bottom"] / h, top=1 - m["top"] / h,
                wspace=m["wgap"] / aw, hspace=m["hgap"] / ah)
    return plt.subplots(rows, cols, figsize=size, gridspec_kw=grid)


#: a log axis spanning more decades than this gets no minor ticks (nor minor grid lines)
MINOR_TICK_DECADES = 6


def save(fig, out_dir: Path, name: str) -> str:
    """Write ``fig`` as ``out_dir/name`` (PNG), close it, return ``name``.

    The default log-axis tick labels are drawn as plain text (:func:`unicode_log_labels`),
    and a log axis over more than :data:`MINOR_TICK_DECADES` decades keeps its major ticks
    only: eight minor lines per decade across a 1e-17 ... 1e-7 difference panel are
    clutter, and creating their ticks was 40 % of a report figure's drawing time.
    """
    _plain_log_labels(fig)
    fig.savefig(Path(out_dir) / name, dpi=DPI)
    plt.close(fig)
    return name


def _plain_log_labels(fig) -> None:
    for ax in fig.axes:
        for a in (ax, *ax.child_axes):
            unicode_log_labels(a)
            for axis, lim in ((a.xaxis, a.get_xlim), (a.yaxis, a.get_ylim)):
                if axis.get_scale() == "log" and _decades(lim()) > MINOR_TICK_DECADES:
                    axis.set_minor_locator(NullLocator())


def _decades(lim) -> float:
    lo, hi = sorted(abs(float(v)) for v in lim)
    return float(np.log10(hi / lo)) if lo > 0 and np.isfinite(hi / lo) else 0.0


def layout_problems(fig, slack: float = 1.0) -> list[str]:
    """What a fixed layout got wrong in ``fig``, as :func:`save` draws it (empty if nothing).

    A panel whose decorations (tick labels, axis labels, title, legend) reach
    outside the figure, two panels whose decorations overlap, or a suptitle
    that overlaps a panel.  ``slack`` [pixels] is forgiven.  This draws the
    figure once (tests, not the report).
    """
    _plain_log_labels(fig)
    renderer = fig.canvas.get_renderer()
    page = fig.bbox.padded(slack)
    boxes = [(i, ax.get_tightbbox(renderer)) for i, ax in enumerate(fig.axes) if ax.get_visible()]
    out = [f"panel {i} ({fig.axes[i].get_title() or fig.axes[i].get_ylabel()!r}) reaches outside the figure"
           for i, box in boxes if not (page.contains(box.x0, box.y0) and page.contains(box.x1, box.y1))]
    out += [f"panels {i} and {j} overlap" for k, (i, a) in enumerate(boxes) for j, b in boxes[k + 1:]
            if a.padded(-slack).overlaps(b.padded(-slack))]
    sup = getattr(fig, "_suptitle", None)
    if sup is not None and sup.get_text():
        box = sup.get_window_extent(renderer)
        out += [f"the suptitle overlaps panel {i}" for i, b in boxes if box.padded(-slack).overlaps(b)]
    return out


def floor(values: np.ndarray, eps: float = 1e-16) -> np.ndarray:
    """``|values|`` floored at ``eps``, for log scales (NaN stays NaN)."""
    return np.maximum(np.abs(values), eps)


def bin_width(t, bins: int = BINS) -> float | None:
    """The bin width [s] of :func:`reduce_line` for times ``t`` [s], or None if ``t`` is left whole.

    The span divided by ``bins``, rounded up to 1, 2 or 5 times a power of ten
    (so that a label reads "max per 10 ms"): at most ``bins`` bins.  None when
    ``t`` has at most ``2 bins`` samples (it is left whole) or no span.
    """
    t = np.asarray(t, dtype=float)
    if t.size <= 2 * bins or not t[-1] > t[0]:
        return None
    raw = (t[-1] - t[0]) / bins
    decade = 10.0 ** np.floor(np.log10(raw))
    return float(next(m * decade for m in (1, 2, 5, 10) if m * decade >= raw * (1 - 1e-12)))


def describe_width(width: float) -> str:
    """A bin width [s] as text: ``"10 ms"``, ``"2 s"``."""
    return f"{width * 1e3:g} ms" if width < 1 else f"{width:g} s"


def reduce_line(t, y, mode: str = "minmax", bins: int = BINS) -> tuple[np.ndarray, np.ndarray]:
    """The samples of the line ``(t, y)`` that the eye can see at the figure's resolution.

    The span of ``t`` is cut into bins of :func:`bin_width` (at most ``bins``):
    bin ``k`` holds ``t[0] + k w <= t < t[0] + (k + 1) w`` (the last one also
    ``t[-1]``); each bin keeps its extreme samples, as they are (the
    result is a subsequence of the input, so times stay in order).

    Parameters
    ----------
    t : array_like
        Sample times [s], finite and non-decreasing.
    y : array_like
        The values (any unit), same length as ``t``.
    mode : {"minmax", "max"}
        ``"minmax"``: each bin's minimum and maximum sample, in time order (for a
        state curve: its extremes survive).  ``"max"``: each bin's maximum only,
        the upper envelope (for a difference on a log scale: a peak above a
        tolerance line is never lost; the dips between peaks are not drawn, so
        the curve then means "max per <width>", see :func:`describe_width`).
    bins : int
        The most bins over the span.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The kept times and values; the input unchanged (as float arrays) when it
        has at most ``2 bins`` samples (a reduction would not thin it by half).

    Notes
    -----
    Non-finite values: a bin with a NaN keeps a NaN (matplotlib draws a gap, as it
    does for the unreduced line, so a failed stretch is never bridged); ``+inf``
    is a maximum and ``-inf`` a minimum like any other value.  Ties keep the
    earliest sample.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape:
        raise ValueError(f"reduce_line: t and y must be 1-D of one length, not {t.shape} and {y.shape}")
    if mode not in ("minmax", "max"):
        raise ValueError(f"reduce_line: mode must be 'minmax' or 'max', not {mode!r}")
    if t.size <= 2 * bins:
        return t, y
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ValueError("reduce_line: times must be finite and non-decreasing")
    width = bin_width(t, bins)
    if width is None:
        return t, y
    n_bins = max(int(np.ceil((t[-1] - t[0]) / width)), 1)
    edges = t[0] + width * np.arange(n_bins)           # bin k: edges[k] <= t < edges[k + 1]
    b = np.searchsorted(edges, t, side="right") - 1    # the last sample joins the last bin
    starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
    nan = np.isnan(y)
    filled = np.where(nan, 0.0, y)
    # sort by bin, then NaN first, then value (stable: ties keep the earliest sample)
    picks = [np.lexsort((-filled, ~nan, b))[starts]]
    if mode == "minmax":
        picks.append(np.lexsort((filled, ~nan, b))[starts])
    idx = np.unique(np.concatenate(picks))
    return t[idx], y[idx]


def max_envelope(t, y, bins: int = BINS) -> tuple[np.ndarray, np.ndarray, str]:
    """``reduce_line(t, y, "max")`` and its legend note (``" (max per 10 ms)"``, or ``""`` if whole)."""
    width = bin_width(t, bins)
    tr, yr = reduce_line(t, y, "max", bins)
    return tr, yr, "" if width is None else f" (max per {describe_width(width)})"


_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
_MATHTEXT = re.compile(r"\$\\mathdefault\{(?P<body>[-\d.]*(\\times)?(10\^\{-?\d+\})?)\}\$")


class UnicodeLogFormatter(LogFormatterSciNotation):
    """matplotlib's log-axis labels (``10⁻⁸``, ``2×10⁻⁸``) as plain text with superscript digits.

    The same labels on the same ticks, without a mathtext parse per label (a
    large share of a log panel's drawing time); anything else is left as mathtext.
    """

    def __call__(self, x, pos=None):
        s = super().__call__(x, pos)
        m = _MATHTEXT.fullmatch(s)
        if m is None:
            return s
        body = m["body"].replace(r"\times", "×")
        return re.sub(r"\^\{(-?\d+)\}", lambda g: g.group(1).translate(_SUPERSCRIPT), body)


def unicode_log_labels(ax, numticks: int | None = None) -> None:
    """Give the log axes of ``ax`` that keep matplotlib's default labels :class:`UnicodeLogFormatter`.

    ``numticks`` (optional) also caps the labelled decades and removes the minor
    ticks, for small plots.
    """
    for axis in (ax.xaxis, ax.yaxis):
        if axis.get_scale() != "log":
            continue
        base = getattr(axis.get_transform(), "base", 10.0)
        for fmt, set_fmt in ((axis.get_major_formatter(), axis.set_major_formatter),
                             (axis.get_minor_formatter(), axis.set_minor_formatter)):
            if type(fmt) is LogFormatterSciNotation:
                set_fmt(UnicodeLogFormatter(base, labelOnlyBase=fmt.labelOnlyBase,
                                            minor_thresholds=fmt.minor_thresholds))
        if numticks is not None:
            axis.set_major_locator(LogLocator(base, numticks=numticks))
            axis.set_minor_locator(NullLocator())


def sampled_ticks(axis, values, fmt: str = "{:g}") -> None:
    """Ticks at the sampled ``values`` only (labelled ``fmt``), no minor ticks: a reader reads off
    the points that were run, not values between them."""
    from matplotlib.ticker import FixedFormatter, FixedLocator
    values = [float(v) for v in values]
    axis.set_major_locator(FixedLocator(values))
    axis.set_major_formatter(FixedFormatter([fmt.format(v) for v in values]))
    axis.set_minor_locator(NullLocator())


def legend_below(ax, ncol: int = 3, fontsize: float = 8, gap_in: float = 0.45):
    """The panel's legend under its x label, off the data (``gap_in`` [in] below the panel's bottom
    edge); the figure's bottom margin (or the gap to the next panel) must leave it room."""
    h = ax.get_position().height * ax.figure.get_figheight()
    return ax.legend(loc="upper center", bbox_to_anchor=(0.5, -gap_in / h), ncol=ncol, fontsize=fontsize,
                     frameon=False, borderaxespad=0.0)


def publish_problems(fig) -> list[str]:
    """What keeps ``fig`` from being published as it is (empty if nothing): a panel (or inset) without
    an x or y label, a label without its unit in brackets, a legend drawn over a line's samples.

    This draws the figure once (tests, not the report).
    """
    renderer = fig.canvas.get_renderer()
    out = []
    for i, ax in enumerate(fig.axes):
        for a in (ax, *ax.child_axes):
            if not a.get_visible() or getattr(a, "_colorbar", None) is not None or a.get_label() == "<colorbar>":
                continue
            name = a.get_title() or f"panel {i}"
            for axis, label in (("x", a.get_xlabel()), ("y", a.get_ylabel())):
                if not label.strip():
                    out.append(f"{name}: no {axis} label")
                elif "[" not in label or "]" not in label:
                    out.append(f"{name}: the {axis} label {label!r} gives no unit in brackets")
            leg = a.get_legend()
            if leg is None:
                continue
            box = leg.get_window_extent(renderer)
            for line in a.get_lines():
                xy = np.column_stack([line.get_xdata(orig=False), line.get_ydata(orig=False)]).astype(float)
                xy = xy[np.all(np.isfinite(xy), axis=1)]
                if not len(xy) or line.get_label().startswith("_"):
                    continue
                px = _along(a.transData.transform(xy), 3.0 if line.get_linestyle() not in ("None", "") else None)
                inside = ((px[:, 0] > box.x0) & (px[:, 0] < box.x1) & (px[:, 1] > box.y0) & (px[:, 1] < box.y1))
                if inside.any():
                    out.append(f"{name}: the legend covers {line.get_label()!r}")
    return out


def _along(px: np.ndarray, step: float | None) -> np.ndarray:
    """Points every ``step`` pixels along the polyline ``px`` (its vertices alone when None)."""
    if step is None or len(px) < 2:
        return px
    seg = np.diff(px, axis=0)
    n = np.maximum(np.ceil(np.hypot(*seg.T) / step).astype(int), 1)
    n = np.minimum(n, 10_000)
    idx = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.vstack([px[:-1][idx] + seg[idx] * frac[:, None], px[-1:]])


def difference_panel(ax, runs, pairs, signal: str, ylabel: str, title: str,
                     line: tuple[float, str] | None = None, extra=None, ncol: int = 3) -> None:
    """``|cand[signal] - ref[signal]|`` of each ``(ref, cand, label, style)`` pair on a log scale.

    A long difference is drawn as its upper envelope (:func:`max_envelope`, the
    maximum per time bin, said under the y label), so a peak above ``line`` is
    never lost.  ``line`` draws a horizontal tolerance or anchor ``(value, label)``;
    ``extra(ax)`` draws anything else (an envelope). The legend goes under the panel
    (:func:`legend_below`, ``ncol`` columns), off the data.
    """
    notes = []
    for ref, cand, label, style in pairs:
        if ref in runs and cand in runs:
            t, d, note = max_envelope(runs[ref].time, floor(runs[cand][signal] - runs[ref][signal]))
            ax.semilogy(t, d, label=label, **style)
            notes += [note] if note and note not in notes else []
    if extra is not None:
        extra(ax)
    if line is not None:
        ax.axhline(line[0], color="k", ls="--", lw=1, label=line[1])
    ax.set_ylabel(ylabel + ("\n" + " ".join(n.strip() for n in notes) if notes else ""))
    ax.set_xlabel("time [s]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    legend_below(ax, ncol)
