"""The sweep plots: the overview puts a failing metric above the line at 1, and failed variants
(no values) neither crash the plots nor pass unseen."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from crossval import sweep_plots as SP
from crossval.core.records import Tolerance

MASS = SimpleNamespace(name="pendulum.mass", values=(1.0, 1.5, 2.0, 2.5))
DAMP = SimpleNamespace(name="shell_roll.damping", values=(0.01, 0.02, 0.03))
POS = "mujoco_planar_vs_analytic_C:ball_position_max_abs_m"       # max bound 2e-8
EXCESS = "analytic_excess_vs_analytic_C:ball_position_max_abs_m"  # min bound 0.1
INFO = "analytic_C_vs_scenario:wall_s"                            # informational
TOL = {POS: (2e-8, "max"), EXCESS: (0.1, "min")}


def _rows(axes, pos, excess, info):
    grid = np.array(np.meshgrid(*[a.values for a in axes], indexing="ij")).reshape(len(axes), -1).T
    rows = []
    for k, combo in enumerate(grid):
        row = {a.name: float(v) for a, v in zip(axes, combo)}
        row.update(variant=f"variants/variant_{k:04d}.xml", status="ok", error="", passed=True, wall_s=0.5)
        for key, vals in ((POS, pos), (EXCESS, excess), (INFO, info)):
            if vals[k] is not None:
                row[key] = vals[k]
        rows.append(row)
    return rows


@pytest.mark.parametrize("bound", ["max", "min"])
def test_ratio_above_one_exactly_when_the_tolerance_refuses_the_value(bound):
    rng = np.random.default_rng(3)
    limit = 2e-8
    values = np.concatenate([limit * 10 ** rng.uniform(-3, 3, 200), [limit, 0.0]])
    r = SP.ratio(values, limit, bound)
    fails = np.array([not Tolerance(limit, "test", bound).admits(v) for v in values])
    np.testing.assert_array_equal(r > 1, fails)
    assert np.isnan(SP.ratio([np.nan], limit, bound)).all()
    assert np.isnan(SP.ratio([1.0], 0.0, bound)).all()          # no ratio expresses a zero limit
    assert SP.ratio([0.0], limit, "min")[0] == np.inf            # zero fails a lower bound


def test_overview_draws_a_failing_metric_above_the_line(tmp_path):
    pos = [1e-9, 5e-9, 3e-8, 6e-8]                               # the last two fail (> 2e-8)
    excess = [5.0, 4.0, 0.05, 3.0]                               # the third fails (< 0.1)
    rows = _rows([MASS], pos, excess, [0.4] * 4)
    metrics = [EXCESS, INFO, POS]
    fig = SP.overview_figure(rows, [MASS], metrics, TOL)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert INFO not in lines                                     # informational: left out
    np.testing.assert_allclose(lines[POS].get_ydata(), np.array(pos) / 2e-8)
    np.testing.assert_allclose(lines[EXCESS].get_ydata(), 0.1 / np.array(excess))
    assert list(lines[POS].get_ydata() > 1) == [False, False, True, True]
    assert list(lines[EXCESS].get_ydata() > 1) == [False, False, True, False]
    assert list(lines["tolerance (ratio 1)"].get_ydata()) == [1, 1]
    lo, hi = fig.axes[0].get_ylim()
    assert lo < min(0.1 / 5.0, 1e-9 / 2e-8) and hi > 6e-8 / 2e-8
    written = SP.write_plots(tmp_path, rows, [MASS], metrics, TOL, jobs=1)
    assert written[0] == "plots/overview.png"
    assert sorted(written[1:]) == sorted(f"plots/{SP.safe_name(m)}.png" for m in metrics)
    assert all((tmp_path / f).stat().st_size > 2000 for f in written)


def test_failed_variants_and_empty_metrics_do_not_crash(tmp_path):
    pos = [1e-9, None, np.nan, 3e-8]                             # a variant with no row value, a NaN
    rows = _rows([MASS], pos, [None] * 4, [0.4, None, 0.2, 0.3])
    rows[1]["status"] = "error"
    metrics = [EXCESS, INFO, POS]
    fig = SP.overview_figure(rows, [MASS], metrics, TOL)
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert np.isnan(lines[POS].get_ydata()[1:3]).all()
    assert np.isnan(lines[EXCESS].get_ydata()).all()             # every variant without this metric
    assert list(lines["no value (error / outside)"].get_xdata()) == [1.5, 2.0]
    written = SP.write_plots(tmp_path, rows, [MASS], metrics, TOL, jobs=2)
    assert all((tmp_path / f).exists() for f in written) and len(written) == 4


def test_two_axes_overview_is_the_worst_ratio_per_cell(tmp_path):
    n = len(MASS.values) * len(DAMP.values)
    pos = [1e-9] * n
    pos[7] = 8e-8                                                # cell (2, 1) fails by 4x
    excess = [1.0] * n
    excess[2] = None                                             # one metric missing in a cell
    rows = _rows([MASS, DAMP], pos, excess, [0.1] * n)
    rows[11] = {k: v for k, v in rows[11].items() if k not in (POS, EXCESS)}   # a failed variant
    worst = SP.cell_grid(rows, [MASS, DAMP], SP.worst(SP.ratios(rows, [POS, EXCESS], TOL), n))
    assert worst[2, 1] == pytest.approx(4.0) and np.sum(worst > 1) == 1
    assert worst[0, 2] == pytest.approx(1e-9 / 2e-8)             # the metric it has
    assert np.isnan(worst[3, 2])
    fig = SP.overview_figure(rows, [MASS, DAMP], [POS, EXCESS, INFO], TOL)
    image = fig.axes[0].get_images()[0].get_array()
    assert image[2, 1] == pytest.approx(np.log10(4.0)) and image[2, 1] > 0
    written = SP.write_plots(tmp_path, rows, [MASS, DAMP], [POS, EXCESS, INFO], TOL, jobs=1)
    assert len(written) == 4 and all((tmp_path / f).stat().st_size > 2000 for f in written)


def test_more_than_two_axes_and_an_existing_plots_folder_are_refused(tmp_path):
    rows = _rows([MASS], [1e-9] * 4, [1.0] * 4, [0.1] * 4)
    with pytest.raises(ValueError, match="one or two axes"):
        SP.write_plots(tmp_path, rows, [MASS, DAMP, MASS], [POS], TOL, jobs=1)
    (tmp_path / "plots").mkdir()
    with pytest.raises(FileExistsError):
        SP.write_plots(tmp_path, rows, [MASS], [POS], TOL, jobs=1)


def test_plots_fit_to_publish(tmp_path):
    """Twice the former resolution, ticks at the sampled values, the parameter's unit on its axis,
    a metric's power of ten in its label (no offset text), and no two overview series alike."""
    from PIL import Image
    from crossval.core.figures import plt
    from crossval.sweep_axes import parameter_unit
    mass = SimpleNamespace(name="pendulum.mass", values=(1.6, 2.0, 2.4, 2.8, 3.2))
    n = len(mass.values)
    rows = _rows([mass], [5.3e-10 + 1e-12 * k for k in range(n)], [2.5] * n, [0.4] * n)
    keys = [f"m{k}_vs_ref:x_{k}_max_abs_m" for k in range(12)]
    for r in rows:
        r.update({k: 1e-9 * (i + 1) for i, k in enumerate(keys)})
    tol = {**TOL, **{k: (2e-8, "max") for k in keys}}
    files = SP.write_plots(tmp_path, rows, [mass], [POS, EXCESS, INFO] + keys, tol, jobs=1)
    with Image.open(tmp_path / files[1]) as one, Image.open(tmp_path / files[0]) as overview:
        assert one.size == (800, 576) and overview.size == (1800, 960)
    fig = SP.overview_figure(rows, [mass], [POS, EXCESS] + keys, tol, ["kg"])
    (ax,) = fig.axes
    assert ax.get_xlabel() == "pendulum.mass [kg]" and list(ax.get_xticks()) == list(mass.values)
    styles = [(ln.get_color(), ln.get_marker(), ln.get_linestyle()) for ln in ax.get_lines() if ln.get_label() in tol]
    assert len(styles) == 14 and len(set(styles)) == 14 and len({c for c, _, _ in styles}) == 14
    plt.close(fig)
    fig, ax = plt.subplots()
    plot = SP._LinePlot(fig, ax, rows, mass, "pendulum.mass [kg]")
    plot.show(POS, SP.values(rows, POS), tol[POS])
    fig.canvas.draw()
    assert ax.get_ylabel() == "ball_position_max_abs_m [1e-10 m]" and ax.yaxis.get_offset_text().get_text() == ""
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1.6", "2", "2.4", "2.8", "3.2"]
    plt.close(fig)
    assert [parameter_unit(SimpleNamespace(name=n_)) for n_ in
            ("pendulum.mass", "pendulum.ipos[2]", "ball.friction[1]", "pendulum.diaginertia[0]")] == \
        ["kg", "m", "m", "kg m²"]
