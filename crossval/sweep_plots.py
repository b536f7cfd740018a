"""The plots of a sweep folder: ``plots/overview.png`` first, then one small PNG per metric.

The overview answers "which variants fail, and on what?" in one picture.  Every
judged metric (one with a tolerance) is drawn as its *ratio* to the tolerance,
oriented so that a ratio above 1 always means a failure:

* ``bound = "max"`` (the value must not exceed the limit): ``value / limit``;
* ``bound = "min"`` (the value must reach the limit): ``limit / value``.

For one axis the ratios of all judged metrics share one log panel with a line
at 1 (the pass limit); for two axes a heat map shows the worst ratio of each
grid point.  Informational metrics (no tolerance) are left out of the overview.

The per-metric plots show each metric's value against the axis (one axis, with
its tolerance as a dashed line) or as a heat map (two axes).  They are drawn on
one figure per process whose line or image is given each metric's data in turn,
with few ticks and no minor ticks: making ticks and laying out text, not the
data, is what a small plot costs. The parameter axes carry their unit
(:func:`parameter_unit`) and ticks at the sampled values; a metric's values are
scaled by a power of ten said in its axis label (no offset text over the title).
"""
from __future__ import annotations

import re
from functools import partial
from pathlib import Path

import numpy as np

from .core.figures import plt, unicode_log_labels
from .core.report_model import metric_unit
from .sweep_axes import axis_label, parameter_ticks, parameter_unit

#: per-metric figure size [in] and resolution [dots per inch] (800 x 576 pixels)
SIZE = (5, 3.6)
DPI = 160
#: overview figure size [in] (the legend of up to ~20 metrics sits to the right of the panel), dpi
OVERVIEW_SIZE = (9, 4.8)
OVERVIEW_DPI = 200
#: the fewest per-metric plots given to a process of their own: a process costs about as much
#: as three plots (a fork and a new figure)
PER_PROCESS = 4
#: heat-map cells annotated with their worst ratio (above this, the colours only)
ANNOTATE_CELLS = 100


def safe_name(metric: str) -> str:
    """The file stem of a metric's plot (``:`` and other non-word characters become ``_``)."""
    return re.sub(r"[^\w.-]", "_", metric)


def values(rows: list[dict], metric: str) -> np.ndarray:
    """``metric`` of every row as floats; NaN where a row has no number (a failed variant)."""
    out = np.full(len(rows), np.nan)
    for i, r in enumerate(rows):
        try:
            out[i] = float(r.get(metric, np.nan))
        except (TypeError, ValueError):
            pass
    return out


def ratio(value, limit: float, bound: str) -> np.ndarray:
    """The value relative to its tolerance, oriented so that > 1 means the value fails.

    Parameters
    ----------
    value : array_like
        The metric's values (any unit; NaN for a variant without a value).
    limit : float
        The tolerance, in the metric's unit.
    bound : {"max", "min"}
        ``"max"``: ratio ``value / limit``; ``"min"``: ratio ``limit / value``, and
        ``+inf`` for a value <= 0 (it fails a positive lower bound).

    Returns
    -------
    numpy.ndarray
        Dimensionless ratios; NaN where the value is NaN, and everywhere when the
        limit is not a positive finite number (no ratio expresses it).
    """
    v = np.asarray(value, dtype=float)
    limit = float(limit)
    if bound not in ("max", "min"):
        raise ValueError(f"bound must be 'max' or 'min', not {bound!r}")
    if not (np.isfinite(limit) and limit > 0):
        return np.full(v.shape, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        if bound == "max":
            return v / limit
        return np.where(v > 0, limit / np.where(v > 0, v, 1.0), np.where(np.isnan(v), np.nan, np.inf))


def ratios(rows: list[dict], metrics: list[str],
           tolerances: dict[str, tuple[float, str]] | None) -> dict[str, np.ndarray]:
    """The ratio (:func:`ratio`) of every judged metric, per row; informational ones left out."""
    tolerances = tolerances or {}
    out = {}
    for m in metrics:
        if m in tolerances and tolerances[m][0] is not None:
            limit, bound = tolerances[m]
            out[m] = ratio(values(rows, m), limit, bound)
    return out


def worst(by_metric: dict[str, np.ndarray], n: int) -> np.ndarray:
    """The largest ratio of each row over the judged metrics (NaN where none has a value)."""
    if not by_metric:
        return np.full(n, np.nan)
    stack = np.vstack(list(by_metric.values()))
    ok = ~np.isnan(stack)
    return np.where(ok.any(axis=0), np.max(np.where(ok, stack, -np.inf), axis=0), np.nan)


def write_plots(folder: Path, rows: list[dict], axes, metrics: list[str],
                tolerances: dict[str, tuple[float, str]] | None, jobs: int,
                base: Path | None = None) -> list[str]:
    """Write ``plots/overview.png`` and one ``plots/<metric>.png`` per metric into ``folder``.

    Parameters
    ----------
    folder : Path
        The sweep folder; ``plots/`` is created in it (it must not exist).
    rows : list of dict
        One row per grid point: the axis values under the axes' names, ``status``,
        and each metric under its key ``"<candidate>_vs_<reference>:<metric>"``.
    axes : sequence
        One or two :class:`crossval.sweep.Axis` (anything with ``name`` and ``values``).
    metrics : list of str
        The metric keys to plot.
    tolerances : dict, optional
        ``key -> (limit, bound)`` of the judged metrics; the others are informational.
    jobs : int
        Processes: the overview is one task and the per-metric plots are shared out in
        chunks of at least :data:`PER_PROCESS`; ``1`` draws everything in this process.
    base : Path, optional
        The base MJCF (a joint field's unit depends on the joint's type).

    Returns
    -------
    list of str
        The files written, relative to ``folder``, the overview first.
    """
    from .core.drawing import FigurePart, draw_parts

    if not 1 <= len(axes) <= 2:
        raise ValueError(f"sweep plots take one or two axes, not {len(axes)}")
    out = Path(folder) / "plots"
    out.mkdir()
    tolerances = tolerances or {}
    jobs = max(1, int(jobs))
    n = max(1, min(jobs, len(metrics) // PER_PROCESS))
    units = [parameter_unit(a, base) for a in axes]
    parts = [FigurePart(lambda out: [overview(out, rows, axes, metrics, tolerances, units)])]
    parts += [FigurePart(partial(_draw_metrics, rows, axes, metrics[i::n], tolerances, units))
              for i in range(n) if metrics[i::n]]
    draw_parts(parts, out, jobs)
    return ["plots/overview.png"] + [f"plots/{safe_name(m)}.png" for m in metrics]


def overview(out: Path, rows: list[dict], axes, metrics: list[str],
             tolerances: dict[str, tuple[float, str]] | None, units=None) -> str:
    """Draw ``overview.png`` into ``out``; return its name."""
    fig = overview_figure(rows, axes, metrics, tolerances, units)
    fig.savefig(out / "overview.png", dpi=OVERVIEW_DPI)
    plt.close(fig)
    return "overview.png"


def overview_figure(rows: list[dict], axes, metrics: list[str],
                    tolerances: dict[str, tuple[float, str]] | None, units=None):
    """The overview figure (see the module docstring), not yet saved.

    One axis: one line per judged metric, labelled with its key, of its
    :func:`ratio` per row, and a line at 1; a ratio off the panel (0 or ``inf``) is
    a marker at the panel's edge, and a row with no value at all an ``x`` at the top.
    Two axes: an image of log10 of the :func:`worst` ratio per grid point.
    """
    by_metric = ratios(rows, metrics, tolerances)
    labels = [axis_label(a, u) for a, u in zip(axes, units or [""] * len(axes))]
    fig, ax = plt.subplots(figsize=OVERVIEW_SIZE)
    if len(axes) == 1:
        fig.subplots_adjust(left=0.09, right=0.54, bottom=0.12, top=0.9)
        _overview_line(ax, rows, axes[0], by_metric, labels[0])
    else:
        fig.subplots_adjust(left=0.11, right=0.84, bottom=0.12, top=0.9)
        _overview_map(fig, ax, rows, axes, by_metric, labels)
    return fig


def _display_range(finite: np.ndarray) -> tuple[float, float]:
    """Log-panel limits that show every positive finite ratio and the line at 1."""
    pos = finite[finite > 0]
    lo = min(pos.min(), 1.0) if pos.size else 1.0
    hi = max(pos.max(), 1.0) if pos.size else 1.0
    return lo / 3, hi * 3


def _overview_line(ax, rows, axis, by_metric, xlabel: str) -> None:
    x = np.array([r[axis.name] for r in rows], dtype=float)
    allr = np.concatenate(list(by_metric.values())) if by_metric else np.array([])
    lo, hi = _display_range(allr[np.isfinite(allr)])
    markers, dashes = "osD^v<>ph", ("-", "--", ":", "-.")
    for k, (m, r) in enumerate(by_metric.items()):
        # 20 colours, 9 markers and 4 line styles: no two of the first 180 series look alike
        style = dict(color=plt.cm.tab20(k % 20), marker=markers[k % len(markers)],
                     ls=dashes[(k // 20) % len(dashes)], ms=3.5, lw=1)
        ax.plot(x, np.where(np.isfinite(r) & (r > 0), r, np.nan), label=m, **style)
        off = np.isinf(r) | (r <= 0)                     # off the panel: drawn at its edge
        if off.any():
            ax.plot(x[off], np.where(np.isinf(r[off]), hi / 1.5, lo * 1.5), ls="none", mec="k", **style)
    none = np.isnan(worst(by_metric, len(rows))) if by_metric else np.zeros(len(rows), bool)
    if none.any():                                       # no judged value at all: a failed variant
        ax.plot(x[none], np.full(none.sum(), hi / 1.5), "kx", ms=6, label="no value (error / outside)")
    ax.axhline(1.0, color="r", ls="--", lw=1, label="tolerance (ratio 1)")
    ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    unicode_log_labels(ax)
    parameter_ticks(ax.xaxis, axis.values)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("value / tolerance [1]  (> 1: fails)")
    ax.set_title(f"{len(by_metric)} judged metrics against their tolerances "
                 "(min bounds: tolerance / value)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0)


def cell_grid(rows, axes, vals: np.ndarray) -> np.ndarray:
    """``vals`` (one per row) on the (first axis, second axis) grid; NaN where no row is."""
    a, b = axes
    grid = np.full((len(a.values), len(b.values)), np.nan)
    for r, v in zip(rows, vals):
        grid[list(a.values).index(r[a.name]), list(b.values).index(r[b.name])] = v
    return grid


def _extent(values) -> tuple[float, float]:
    """Image edges that centre each cell on its axis value (half a step beyond the ends)."""
    v = np.asarray(values, dtype=float)
    half = 0.5 * (v[-1] - v[0]) / (len(v) - 1) if len(v) > 1 else 0.5 * (abs(v[0]) or 1.0)
    return v[0] - half, v[-1] + half


def _overview_map(fig, ax, rows, axes, by_metric, labels) -> None:
    from matplotlib.colors import TwoSlopeNorm

    grid = cell_grid(rows, axes, worst(by_metric, len(rows)))
    with np.errstate(divide="ignore", invalid="ignore"):      # a ratio <= 0 passes by any margin
        data = np.where(grid > 0, np.log10(np.where(grid > 0, grid, 1.0)), np.where(np.isnan(grid), np.nan, -np.inf))
    fin = data[np.isfinite(data)]
    span = max(float(np.abs(fin).max()) if fin.size else 1.0, 1e-3)
    im = ax.imshow(np.clip(data, -span, span), origin="lower", aspect="auto", cmap="RdBu_r",
                   norm=TwoSlopeNorm(0.0, -span, span), extent=_extent(axes[1].values) + _extent(axes[0].values))
    fig.colorbar(im, ax=ax, label="log10 worst value / tolerance  (> 0: fails)")
    if grid.size <= ANNOTATE_CELLS:
        for i, va in enumerate(axes[0].values):
            for j, vb in enumerate(axes[1].values):
                g = grid[i, j]
                ax.text(vb, va, "no value" if np.isnan(g) else f"{g:.2g}", ha="center", va="center",
                        fontsize=7, color="k")
    parameter_ticks(ax.xaxis, axes[1].values)
    parameter_ticks(ax.yaxis, axes[0].values)
    ax.set_xlabel(labels[1])
    ax.set_ylabel(labels[0])
    ax.set_title(f"worst of {len(by_metric)} judged metrics against its tolerance", fontsize=9)


def _draw_metrics(rows: list[dict], axes, metrics: list[str], tolerances, units, out: Path) -> list[str]:
    """One process's share of the per-metric plots, on one figure whose artists are updated.

    The line (or image), the tolerance line, the labels and the ticks are made once
    and given each metric's data: a new figure, or ``ax.clear()``, would make every
    tick and text again, which is most of what a small plot costs.
    """
    fig, ax = plt.subplots(figsize=SIZE)
    fig.subplots_adjust(left=0.17, right=0.78 if len(axes) == 2 else 0.96, bottom=0.14, top=0.86)
    title = ax.set_title("", fontsize=8, y=1.0, pad=4)     # a fixed place: no title layout per save
    empty = ax.text(0.5, 0.5, "no value (every variant failed)", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8, visible=False)
    labels = [axis_label(a, u) for a, u in zip(axes, units)]
    plot = _LinePlot(fig, ax, rows, axes[0], labels[0]) if len(axes) == 1 else _MapPlot(fig, ax, rows, axes, labels)
    for metric in metrics:
        vals = values(rows, metric)
        empty.set_visible(not np.isfinite(vals).any())
        tol = tolerances.get(metric)
        plot.show(metric, vals, tol)
        judged = tol is not None and tol[0] is not None
        rule = f"passes if {'≤' if judged and tol[1] == 'max' else '≥'} {tol[0]:.3g}" if judged else "informational"
        title.set_text(f"{metric}\n{rule}")
        fig.savefig(out / f"{safe_name(metric)}.png", dpi=DPI)
    plt.close(fig)
    return [f"{safe_name(m)}.png" for m in metrics]


class _LinePlot:
    """One axis: the metric against the axis values, its tolerance dashed where it is in range.

    The y range is the values' own (the tolerance, which may be decades away, is in
    the title and the overview), on a log scale when they are positive and span
    more than a decade, else linear: a log axis narrower than a decade has no
    labelled tick.
    """

    def __init__(self, fig, ax, rows, axis, xlabel: str):
        self.ax = ax
        self.x = np.array([r[axis.name] for r in rows], dtype=float)
        (self.line,) = ax.plot(self.x, np.full(self.x.size, np.nan), "o-")
        self.limit = ax.axhline(1.0, color="r", ls="--", lw=1, visible=False)
        parameter_ticks(ax.xaxis, axis.values)
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
        self.ylabel = ax.set_ylabel("", fontsize=7)

    def show(self, metric, vals, tolerance) -> None:
        from matplotlib.ticker import MaxNLocator, ScalarFormatter

        ax = self.ax
        fin = vals[np.isfinite(vals)]
        log = bool(fin.size and np.all(fin > 0) and fin.max() > 10 * fin.min())
        # a linear axis of tiny or huge numbers: the power of ten goes into the label, not over the title
        big = float(np.abs(fin).max()) if fin.size else 0.0
        exp = int(np.floor(np.log10(big))) if big > 0 and not log else 0
        exp = exp if exp < -2 or exp > 3 else 0
        scale = 10.0 ** exp
        self.line.set_ydata(vals / scale)
        judged = tolerance is not None and tolerance[0] is not None
        self.limit.set_visible(judged)
        if judged:
            self.limit.set_ydata([tolerance[0] / scale] * 2)
        ax.set_yscale("log" if log else "linear")
        if log:
            unicode_log_labels(ax, numticks=5)
        else:
            ax.yaxis.set_major_locator(MaxNLocator(5))
            fmt = ScalarFormatter(useOffset=False)
            fmt.set_scientific(False)
            ax.yaxis.set_major_formatter(fmt)
        if fin.size:
            lo, hi = fin.min() / scale, fin.max() / scale
            pad = (hi / lo) ** 0.05 if log else 0.05 * (hi - lo)
            flat = abs(lo) * 0.05 or 1.0
            ax.set_ylim(*((lo / pad, hi * pad) if log else ((lo - pad, hi + pad) if hi > lo else (lo - flat, hi + flat))))
        else:
            ax.set_ylim(0.0, 1.0)
        ax.set_xlim(*_pad(self.x))
        name = metric.split(":", 1)[-1]
        unit = metric_unit(name) or "1"
        self.ylabel.set_text(f"{name} [{unit}]" if not exp else f"{name} [1e{exp} {unit}]")


class _MapPlot:
    """Two axes: the metric on the grid (log10 of its magnitude if all positive), one colour bar."""

    def __init__(self, fig, ax, rows, axes, labels):
        from matplotlib.ticker import MaxNLocator

        self.rows, self.axes = rows, axes
        shape = (len(axes[0].values), len(axes[1].values))
        self.image = ax.imshow(np.zeros(shape), origin="lower", aspect="auto",
                               extent=_extent(axes[1].values) + _extent(axes[0].values))
        cax = fig.add_axes([0.8, 0.14, 0.03, 0.72])
        self.bar = fig.colorbar(self.image, cax=cax, ticks=MaxNLocator(5))
        parameter_ticks(ax.xaxis, axes[1].values)
        parameter_ticks(ax.yaxis, axes[0].values)
        ax.set_xlabel(labels[1])
        ax.set_ylabel(labels[0])

    def show(self, metric, vals, tolerance) -> None:
        grid = cell_grid(self.rows, self.axes, vals)
        pos = grid[np.isfinite(grid)]
        logged = bool(pos.size and np.all(pos > 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            data = np.ma.masked_invalid(np.log10(np.abs(grid)) if logged else grid)
        self.image.set_data(data)
        fin = data.compressed()
        lo, hi = (fin.min(), fin.max()) if fin.size else (0.0, 1.0)
        self.image.set_clim(lo, hi if hi > lo else lo + 1.0)
        unit = metric_unit(metric.split(":", 1)[-1]) or "1"
        self.bar.set_label(f"log10 of the value in {unit}" if logged else f"value [{unit}]", fontsize=7)


def _pad(x: np.ndarray) -> tuple[float, float]:
    """Axis limits 5 % beyond the values (one unit either side of a single value)."""
    lo, hi = float(np.min(x)), float(np.max(x))
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    return lo - pad, hi + pad
