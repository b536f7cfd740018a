"""Figures of the shell-pendulum report (Agg backend, PNG).

Lines of 10,000 samples are reduced to what the figure can show
(:func:`crossval.core.figures.reduce_line`): state curves and held torques keep
each time bin's minimum and maximum, differences their maximum per bin.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from crossval.core.drawing import FigurePart
from crossval.core.figures import (difference_panel, floor, max_envelope, new_figure, reduce_line, sampled_ticks,
                                   save)

from .scenarios import PAPER_POSITION_FIGURE

PAPER_LINE = (PAPER_POSITION_FIGURE, "paper: 2e-8 m")
DIFF_LABEL = "|ball position difference| [m]"

_STYLE = {
    "analytic_C": dict(color="k", lw=2.2, label="analytic C (tight)"),
    "mujoco_planar": dict(color="tab:blue", lw=1.2, ls="--", label="MuJoCo planar"),
    "mujoco_contact": dict(color="tab:green", lw=1.2, ls=":", label="MuJoCo contact"),
    "analytic_excess": dict(color="tab:red", lw=2.2, label="analytic C, excess torque"),
    "mujoco_excess": dict(color="tab:orange", lw=1.2, ls="--", label="MuJoCo planar, excess torque"),
}


def _formulation_envelope(traj, key):
    others = [t for name, t in traj.items()
              if name.startswith("analytic_") and len(name) == len("analytic_A") and name != "analytic_C"]
    if not others:
        return None
    return np.max([np.abs(t[key] - traj["analytic_C"][key]) for t in others], axis=0)


def figure_open_loop(traj: dict, out: Path) -> str:
    """The paper's Fig. 2: A ball position (inset: torque), B differences on a log scale."""
    fig, (a, b) = new_figure(2, 1, size=(8, 8.6), bottom=1.25)
    for name, st in _STYLE.items():
        if name in traj:
            a.plot(*reduce_line(traj[name].time, traj[name]["ball_position"]), **st)
    a.set_ylabel("ball position x [m]")
    a.set_xlabel("time [s]")
    a.set_title("A) open loop: raised-cosine pulse; the excess reaction torque doubles the travel")
    a.legend(loc="upper left", fontsize=8)
    a.grid(alpha=0.3)
    ins = a.inset_axes([0.64, 0.12, 0.33, 0.23])
    ref = traj["analytic_C"]
    ins.step(*reduce_line(ref.time[:-1], ref.inputs["motor_torque"]), where="post", color="k", lw=1)
    ins.set_title("held motor torque", fontsize=7)
    ins.set_xlabel("time [s]", fontsize=7, labelpad=1)
    ins.set_ylabel("τ [N m]", fontsize=7, labelpad=1)
    ins.tick_params(labelsize=7)
    pairs = [("analytic_C", "mujoco_planar", "MuJoCo planar - analytic C", dict(color="tab:blue")),
             ("analytic_C", "mujoco_contact", "MuJoCo contact - analytic C", dict(color="tab:green")),
             ("analytic_excess", "mujoco_excess", "excess: MuJoCo - analytic", dict(color="tab:orange")),
             ("analytic_C", "analytic_C_ode45", "ode45 settings - tight", dict(color="tab:purple"))]
    env = _formulation_envelope(traj, "ball_position")

    def envelope(ax):
        if env is not None:
            t, e, _ = max_envelope(ref.time, floor(env))
            ax.semilogy(t, e, color="0.5", label="max over A,B,D,E,F - C")
    difference_panel(b, traj, pairs, "ball_position", DIFF_LABEL, "B) ball location difference",
                     PAPER_LINE, envelope)
    return save(fig, out, "fig2_open_loop.png")


def figure_closed_loop(traj: dict, out: Path) -> str:
    """The paper's Fig. 3: A ball velocity, B motor torque, C differences."""
    fig, (a, b, c) = new_figure(3, 1, size=(8, 10.6), bottom=1.1)
    for name, st in _STYLE.items():
        if name in traj:
            a.plot(*reduce_line(traj[name].time, traj[name]["ball_rate"]), **st)
            b.step(*reduce_line(traj[name].time[:-1], traj[name].inputs["motor_torque"]), where="post", **st)
    a.axhline(-5.0, color="0.6", lw=0.8)
    a.set_ylabel("ball angular velocity [rad/s]")
    a.set_title("A) PI control of the ball velocity to -5 rad/s")
    a.legend(fontsize=8)
    b.set_ylabel("motor torque [N m]")
    b.set_title("B) the excess reaction torque halves the predicted steady motor torque")
    for ax in (a, b):
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    pairs = [("analytic_C", "mujoco_planar", "MuJoCo planar - analytic C", dict(color="tab:blue")),
             ("analytic_C", "mujoco_contact", "MuJoCo contact - analytic C", dict(color="tab:green")),
             ("analytic_excess", "mujoco_excess", "excess: MuJoCo - analytic", dict(color="tab:orange"))]
    difference_panel(c, traj, pairs, "ball_position", DIFF_LABEL, "C) ball location difference",
                     PAPER_LINE, ncol=2)
    return save(fig, out, "fig3_closed_loop.png")


def figure_convergence(points, orders, out: Path) -> str:
    fig, ax = new_figure(size=(7, 5))
    for integ, color in (("RK4", "tab:blue"), ("implicitfast", "tab:red")):
        pts = [p for p in points if p.integrator == integ]
        dt = np.array([p.timestep for p in pts])
        ax.loglog(dt, [p.error for p in pts], "o-", color=color,
                  label=f"{integ}: ball position error (order {orders[integ]:.2f})")
        ax.loglog(dt, [p.device for p in pts], "s:", color=color, alpha=0.6,
                  label=f"{integ}: rolling-coupling violation")
    ax.axhline(PAPER_POSITION_FIGURE, color="k", ls="--", lw=1, label="paper: 2e-8 m")
    ax.set_xlabel("MuJoCo timestep [s]")
    ax.set_ylabel("max difference to analytic C [m]")
    ax.set_title("planar twin: convergence in the timestep (open loop, 4 ms hold)")
    ax.grid(True, which="both", alpha=0.3)
    sampled_ticks(ax.xaxis, sorted({p.timestep for p in points}))
    ax.legend(fontsize=8, loc="center left")
    return save(fig, out, "convergence.png")


def parts(result) -> list[FigurePart]:
    """The section's figures: Fig. 2 and Fig. 3 reproduced, and the convergence study."""
    runs = {name: res.runs for name, res in result.scenarios.items()}
    out = []
    if "open_loop" in runs:
        out.append(FigurePart.one(figure_open_loop, runs["open_loop"], cost=3.0))
    if "closed_loop" in runs:
        out.append(FigurePart.one(figure_closed_loop, runs["closed_loop"], cost=2.0))
    if "convergence" in result.studies:
        points, orders = result.studies["convergence"]
        out.append(FigurePart.one(figure_convergence, points, orders))
    return out

