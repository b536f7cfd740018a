"""Figures of the shell-pendulum report (Agg backend, PNG)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .scenarios import PAPER_POSITION_FIGURE  # noqa: E402

_STYLE = {
    "analytic_C": dict(color="k", lw=2.2, label="analytic C (tight)"),
    "mujoco_planar": dict(color="tab:blue", lw=1.2, ls="--", label="MuJoCo planar"),
    "mujoco_contact": dict(color="tab:green", lw=1.2, ls=":", label="MuJoCo contact"),
    "analytic_excess": dict(color="tab:red", lw=2.2, label="analytic C, excess torque"),
    "mujoco_excess": dict(color="tab:orange", lw=1.2, ls="--", label="MuJoCo planar, excess torque"),
}


def _floor(v: np.ndarray) -> np.ndarray:
    return np.maximum(np.abs(v), 1e-16)


def _diff_panel(ax, traj, pairs, title, extra=None):
    """|ball position difference| of each (reference, candidate) pair, log scale, paper's line."""
    for ref, cand, label, style in pairs:
        if ref in traj and cand in traj:
            ax.semilogy(traj[ref].time, _floor(traj[cand]["ball_position"] - traj[ref]["ball_position"]),
                        label=label, **style)
    if extra is not None:
        extra(ax)
    ax.axhline(PAPER_POSITION_FIGURE, color="k", ls="--", lw=1, label="paper: 2e-8 m")
    ax.set_ylabel("|ball position difference| [m]")
    ax.set_xlabel("time [s]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")


def _save(fig, out: Path, name: str) -> str:
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _formulation_envelope(traj, key):
    others = [t for name, t in traj.items()
              if name.startswith("analytic_") and len(name) == len("analytic_A") and name != "analytic_C"]
    if not others:
        return None
    return np.max([np.abs(t[key] - traj["analytic_C"][key]) for t in others], axis=0)


def figure_open_loop(traj: dict, out: Path) -> str:
    """The paper's Fig. 2: A ball position (inset: torque), B differences on a log scale."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 8), constrained_layout=True)
    for name, st in _STYLE.items():
        if name in traj:
            a.plot(traj[name].time, traj[name]["ball_position"], **st)
    a.set_ylabel("ball position x [m]")
    a.set_xlabel("time [s]")
    a.set_title("A) open loop: raised-cosine pulse; the excess reaction torque doubles the travel")
    a.legend(loc="upper left", fontsize=8)
    a.grid(alpha=0.3)
    ins = a.inset_axes([0.62, 0.1, 0.35, 0.3])
    ref = traj["analytic_C"]
    ins.step(ref.time[:-1], ref.inputs["motor_torque"], where="post", color="k", lw=1)
    ins.set_title("held motor torque [N m]", fontsize=7)
    ins.tick_params(labelsize=7)
    pairs = [("analytic_C", "mujoco_planar", "MuJoCo planar - analytic C", dict(color="tab:blue")),
             ("analytic_C", "mujoco_contact", "MuJoCo contact - analytic C", dict(color="tab:green")),
             ("analytic_excess", "mujoco_excess", "excess: MuJoCo - analytic", dict(color="tab:orange")),
             ("analytic_C", "analytic_C_ode45", "ode45 settings - tight", dict(color="tab:purple"))]
    env = _formulation_envelope(traj, "ball_position")

    def envelope(ax):
        if env is not None:
            ax.semilogy(ref.time, _floor(env), color="0.5", label="max over A,B,D,E,F - C")
    _diff_panel(b, traj, pairs, "B) ball location difference", envelope)
    return _save(fig, out, "fig2_open_loop.png")


def figure_closed_loop(traj: dict, out: Path) -> str:
    """The paper's Fig. 3: A ball velocity, B motor torque, C differences."""
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(8, 10), constrained_layout=True)
    for name, st in _STYLE.items():
        if name in traj:
            a.plot(traj[name].time, traj[name]["ball_rate"], **st)
            b.step(traj[name].time[:-1], traj[name].inputs["motor_torque"], where="post", **st)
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
    _diff_panel(c, traj, pairs, "C) ball location difference")
    return _save(fig, out, "fig3_closed_loop.png")


def figure_convergence(points, orders, out: Path) -> str:
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    for integ, color in (("RK4", "tab:blue"), ("implicitfast", "tab:red")):
        pts = [p for p in points if p.integrator == integ]
        dt = np.array([p.timestep for p in pts])
        ax.loglog(dt, [p.position_error_m for p in pts], "o-", color=color,
                  label=f"{integ}: ball position error (order {orders[integ]:.2f})")
        ax.loglog(dt, [p.coupling_violation_m for p in pts], "s:", color=color, alpha=0.6,
                  label=f"{integ}: rolling-coupling violation")
    ax.axhline(PAPER_POSITION_FIGURE, color="k", ls="--", lw=1, label="paper: 2e-8 m")
    ax.set_xlabel("MuJoCo timestep [s]")
    ax.set_ylabel("max difference to analytic C [m]")
    ax.set_title("planar twin: convergence in the timestep (open loop, 4 ms hold)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out, "convergence.png")
