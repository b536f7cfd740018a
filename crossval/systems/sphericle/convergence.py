"""The timestep sweep of the turning run: the 8-s track error against the MuJoCo timestep.

The twin is recompiled (:func:`crossval.core.studies.retimed`) at each timestep of
:data:`.scenarios.CONVERGENCE_STEPS` and run for the first 8 s of the turning
scenario; its floor track is compared with the scenario's analytic run.  The
observed order is the least-squares slope of log(error) against log(dt)
(:func:`crossval.core.metrics.observed_order`).

The sweep is part of the (non-quick) turning scenario rather than a harness
study: it needs the scenario's analytic reference (a study cannot see the
scenario runs, so it would integrate the 8-s reference and rerun the MJCF-dt twin
a second time), and its three coarse runs cost 56 000 MuJoCo steps (about 0.4 s).
The generic study of :mod:`crossval.core.studies` compares a signal component by
component; our aim's metric is the Euclidean track distance.
"""
from __future__ import annotations

from functools import partial
from typing import Mapping

import numpy as np

from analytic.sphericle.params import Params
from crossval.core.contract import Comparison, Scenario, Side
from crossval.core.metrics import observed_order
from crossval.core.trajectory import Trajectory

from . import scenarios as sc

SWEEP = "mujoco(dt sweep)"


def label(dt: float) -> str:
    """The record candidate (and side label) of the twin run at timestep ``dt`` [s]."""
    return f"mujoco(dt={dt:g})"


def sides(path: str, params: Params, scenario: Scenario, mjcf_timestep: float, run) -> list[Side]:
    """The twin over the first 8 s at each study timestep other than the MJCF's (``run``: the runner)."""
    window = min(scenario.t_final, sc.TRACK_WINDOW)
    return [Side(label(dt), "study", partial(run, path, params, scenario, t_final=window, timestep=dt,
                                             label=label(dt)), window * mjcf_timestep / dt)
            for dt in sc.CONVERGENCE_STEPS if abs(dt - mjcf_timestep) > 1e-12]


def points(analytic: Trajectory, mujoco: Trajectory, runs: Mapping[str, Trajectory], i8: int):
    """(timesteps [s], 8-s track errors [m]): the MJCF's own timestep first, then the study's."""
    dts = [mujoco.meta["timestep"]]
    errs = [float(np.hypot(*(analytic["xy"][:i8 + 1] - mujoco["xy"][:i8 + 1]).T).max())]
    for dt in sc.CONVERGENCE_STEPS:
        r = runs.get(label(dt))
        if r is not None and abs(dt - dts[0]) > 1e-12:
            dts.append(dt)
            errs.append(float(np.hypot(*(analytic["xy"][:i8 + 1] - r["xy"]).T).max()))
    return dts, errs


def comparisons(reference: str, analytic: Trajectory, mujoco: Trajectory, runs: Mapping[str, Trajectory],
                i8: int, value) -> list[Comparison]:
    """Track error per timestep, the observed order and the spread of the error constant
    (``value(reference, candidate, metric, v, tolerance, wall)`` builds a comparison)."""
    dts, errs = points(analytic, mujoco, runs, i8)
    if len(dts) < 2:
        return []
    wall = sum(runs[label(dt)].wall_s for dt in dts[1:])
    out = [value(reference, label(dt), "track_8s_max_abs_m", e, sc.informational("timestep convergence study"), wall)
           for dt, e in sorted(zip(dts, errs))]
    out.append(value(reference, SWEEP, "convergence_order", observed_order(dts, errs),
                     sc.with_note(sc.CONVERGENCE_ORDER, "least-squares slope of log(track error) vs log(dt) over "
                                  f"dt={sorted(dts)}"), wall))
    c_err = np.array(errs) / np.array(dts)
    out.append(value(reference, SWEEP, "track_error_constant_spread_rel", float(np.ptp(c_err) / c_err.min()),
                     sc.informational("(max - min) / min of track error / dt over the sweep: the stability of "
                                      "the error constant that justifies the Richardson factor 0.1"), wall))
    return out

