"""The figure helpers: the line reducer keeps what the eye must see, the fixed layout holds.

The reducer is checked against per-bin extremes computed here by a plain loop;
the layout check (:func:`crossval.core.figures.layout_problems`) is shown to
catch a bad layout and is then run on every report figure of the three systems.
"""
from __future__ import annotations

from collections import namedtuple
from types import SimpleNamespace

import numpy as np
import pytest

from crossval.core import figures as F


def _bins(t, bins=F.BINS):
    """Sample indices of each bin, by a plain loop over the bin edges (independent of the reducer)."""
    w = F.bin_width(t, bins)
    n_bins = int(np.ceil((t[-1] - t[0]) / w))
    out = []
    for k in range(n_bins):
        lo, hi = t[0] + k * w, t[0] + (k + 1) * w
        inside = (t >= lo) & ((t < hi) if k < n_bins - 1 else (t <= t[-1]))
        if inside.any():
            out.append(np.flatnonzero(inside))
    return out


def _line(n=10_001, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, n)
    return t, np.abs(np.sin(3 * t)) * 1e-9 + rng.random(n) * 1e-12


def test_max_keeps_each_bins_maximum_and_a_single_sample_spike():
    t, y = _line()
    y[4321] = 5e-8                                           # one sample above a 2e-8 tolerance
    tr, yr = F.reduce_line(t, y, "max")
    bins = _bins(t)
    assert len(tr) == len(bins) <= F.BINS
    for k, idx in enumerate(bins):
        j = idx[np.argmax(y[idx])]
        assert (tr[k], yr[k]) == (t[j], y[j]), f"bin {k}"
    assert yr.max() == 5e-8 and tr[np.argmax(yr)] == t[4321]


def test_minmax_keeps_each_bins_minimum_and_maximum():
    t, y = _line(seed=1)
    y[777] = -3.0                                            # a single-sample dip and spike
    y[9000] = 4.0
    tr, yr = F.reduce_line(t, y, "minmax")
    kept = set(zip(tr.tolist(), yr.tolist()))
    for idx in _bins(t):
        for j in (idx[np.argmin(y[idx])], idx[np.argmax(y[idx])]):
            assert (t[j], y[j]) in kept
    assert yr.min() == -3.0 and yr.max() == 4.0
    assert len(tr) <= 2 * F.BINS < len(t)


@pytest.mark.parametrize("mode", ["max", "minmax"])
def test_short_line_is_returned_unchanged(mode):
    t, y = _line(n=2 * F.BINS)
    y[5] = np.nan
    tr, yr = F.reduce_line(t, y, mode)
    np.testing.assert_array_equal(tr, t)
    np.testing.assert_array_equal(yr, y)                     # NaN included
    assert F.bin_width(t) is None and F.max_envelope(t, y)[2] == ""


@pytest.mark.parametrize("mode", ["max", "minmax"])
def test_times_stay_in_order_and_are_input_samples(mode):
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.exponential(1e-3, 20_000))             # non-uniform sampling
    y = rng.standard_normal(t.size)
    tr, yr = F.reduce_line(t, y, mode)
    assert np.all(np.diff(tr) > 0)
    idx = np.searchsorted(t, tr)
    np.testing.assert_array_equal(t[idx], tr)
    np.testing.assert_array_equal(y[idx], yr)
    with pytest.raises(ValueError, match="non-decreasing"):
        F.reduce_line(t[::-1], y, mode)


def test_nan_bin_is_a_gap_and_infinities_are_extremes():
    t, y = _line()
    bins = _bins(t)
    nan_bin, inf_bin, ninf_bin = bins[10], bins[500], bins[900]
    y[nan_bin[2]] = np.nan
    y[inf_bin[3]] = np.inf
    y[ninf_bin[1]] = -np.inf
    tr, yr = F.reduce_line(t, y, "max")
    assert np.isnan(yr[10]) and np.isnan(yr).sum() == 1      # the NaN bin only: not bridged
    assert yr[500] == np.inf
    assert np.all(np.isfinite(np.delete(yr, [10, 500])))
    tr, yr = F.reduce_line(t, y, "minmax")
    in_bin = (tr >= t[ninf_bin[0]]) & (tr <= t[ninf_bin[-1]])
    assert -np.inf in yr[in_bin] and np.isnan(yr).sum() >= 1


def test_bin_width_is_a_round_number_giving_at_most_bins():
    for span, n, want in ((10.0, 10_001, 0.01), (30.0, 6001, 0.02), (2.0, 60_001, 0.002)):
        t = np.linspace(0, span, n)
        w = F.bin_width(t)
        assert w == pytest.approx(want) and span / w <= F.BINS
        assert len(F.reduce_line(t, t, "max")[0]) <= F.BINS
    assert F.describe_width(0.01) == "10 ms" and F.describe_width(2.0) == "2 s"


def test_difference_panel_draws_the_envelope_and_says_so():
    t, y = _line()
    spike = np.zeros_like(y)
    spike[6001] = 3e-8

    class Run(dict):                                         # a trajectory: signals by name, .time
        time = t

    runs = {"ref": Run(x=y), "cand": Run(x=y + spike)}
    fig, ax = F.new_figure()
    F.difference_panel(ax, runs, [("ref", "cand", "cand - ref", {})], "x", "|dx| [m]", "t", (2e-8, "tol"))
    line = ax.get_lines()[0]
    assert len(line.get_xdata()) <= F.BINS
    assert line.get_ydata().max() == 3e-8 and "max per 10 ms" in ax.get_ylabel()


def test_unicode_log_labels_read_as_matplotlibs():
    for lo, hi in ((1e-12, 3e-3), (1e-4, 5e-3), (0.5, 20.0)):
        texts = []
        for plain in (False, True):
            fig, ax = F.plt.subplots()
            ax.semilogy([0, 1], [lo, hi])
            if plain:
                F.unicode_log_labels(ax)
            fig.canvas.draw()
            texts.append([x.get_text() for x in ax.get_yticklabels() + ax.get_yticklabels(minor=True)])
        math = [s.replace("$\\mathdefault{", "").replace("}$", "").replace("\\times", "×") for s in texts[0]]
        sup = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
        plain = [s.translate(sup) for s in texts[1]]
        assert len(plain) == len(math) and all("$" not in s for s in texts[1])
        assert [m.replace("^{", "").replace("}", "") for m in math] == plain


def test_a_log_axis_over_many_decades_keeps_its_major_ticks_only(tmp_path):
    fig, (wide, narrow) = F.new_figure(2, 1, size=(6, 6))
    wide.semilogy([0, 1], [1e-17, 1e-7])
    narrow.semilogy([0, 1], [1e-3, 1e-1])
    F.save(fig, tmp_path, "ticks.png")
    assert len(wide.yaxis.get_minorticklocs()) == 0 and len(wide.yaxis.get_majorticklocs()) >= 5
    assert len(narrow.yaxis.get_minorticklocs()) > 0          # two decades: minor ticks kept
    assert (tmp_path / "ticks.png").stat().st_size > 0


def test_publish_check_catches_missing_labels_units_and_a_legend_on_the_data():
    fig, (a, b) = F.new_figure(2, 1, size=(6, 6))
    a.plot([0, 1], [0, 1], label="line")
    a.set_xlabel("time [s]")
    a.set_ylabel("height")
    a.legend(loc="center")
    b.plot([0, 1], [0, 1], label="line")
    b.set(xlabel="time [s]", ylabel="height [m]")
    F.legend_below(b)
    problems = F.publish_problems(fig)
    assert problems == ["panel 0: the y label 'height' gives no unit in brackets",
                        "panel 0: the legend covers 'line'"], problems
    fig, ax = F.new_figure(size=(6, 4))
    ax.plot([0, 1], [0, 1])
    assert F.publish_problems(fig) == ["panel 0: no x label", "panel 0: no y label"]


def test_layout_check_catches_overlap_clipping_and_a_covered_suptitle():
    fig, axs = F.new_figure(2, 1, size=(6, 5), hgap=0.05)
    for a in axs:
        a.semilogy([0, 1], [1e-9, 1])
        a.set_xlabel("time [s]")
        a.set_title("t")
    assert F.layout_problems(fig) == ["panels 0 and 1 overlap"]
    fig, ax = F.new_figure(size=(6, 4), left=0.3)
    ax.plot([0, 1e5], [0, 1e5])
    ax.set_ylabel("a long label", fontsize=30)
    assert "reaches outside the figure" in F.layout_problems(fig)[0]
    fig, ax = F.new_figure(size=(6, 4), top=0.1)
    fig.suptitle("sup")
    assert F.layout_problems(fig) == ["the suptitle overlaps panel 0"]
    fig, ax = F.new_figure(size=(6, 4))
    ax.set(title="fits", xlabel="x", ylabel="y")
    assert F.layout_problems(fig) == []
    with pytest.raises(ValueError, match="no room"):
        F.new_figure(3, 1, size=(4, 2))
    with pytest.raises(TypeError, match="unknown"):
        F.new_figure(gap=1)


# ------------------------------------------------------------------ the report's own figures

FIGURE_MODULES = ("crossval.systems.shell_pendulum.figures", "crossval.systems.sphericle.figures",
                  "crossval.systems.butterfly.figures")


@pytest.fixture
def checked_save(monkeypatch):
    """Every figure the system modules save is checked by layout_problems first."""
    import importlib

    problems = {}
    for name in FIGURE_MODULES:
        mod = importlib.import_module(name)
        real = mod.save

        def save(fig, out, file, real=real):
            problems[file] = F.layout_problems(fig) + F.publish_problems(fig)
            return real(fig, out, file)

        monkeypatch.setattr(mod, "save", save)
    return problems


@pytest.fixture(scope="module")
def quick_results():
    from crossval.core.harness import run
    from crossval.systems import get_system
    plan = {"shell_pendulum": None, "sphericle": ["turning", "straight", "kinematic"], "butterfly": ["pulse"]}
    return {name: run(get_system(name), scenarios=scs, quick=True, checks=False) for name, scs in plan.items()}


def test_report_figures_fit_their_fixed_layout(quick_results, checked_save, tmp_path):
    from crossval.systems import get_system
    from crossval.systems.shell_pendulum import figures as shell
    from crossval.systems.sphericle import figures as sph

    written = []
    for name, result in quick_results.items():
        written += get_system(name).figures(result, tmp_path)
    Point = namedtuple("Point", "integrator timestep error device")
    dts = np.array([2.5e-4, 5e-4, 1e-3, 2e-3, 4e-3])
    points = [Point(i, dt, c * dt ** p, 1.5 * c * dt ** p) for i, c, p in (("RK4", 2e-3, 2), ("implicitfast", 0.2, 1))
              for dt in dts]
    written.append(shell.figure_convergence(points, {"RK4": 2.0, "implicitfast": 1.0}, tmp_path))
    written.append(sph.convergence_figure(SimpleNamespace(records=[]), dts, 0.7 * dts, tmp_path))
    assert len(written) == 10 and all((tmp_path / f).stat().st_size > 10_000 for f in written)
    assert set(checked_save) == set(written)
    assert {f: p for f, p in checked_save.items() if p} == {}
