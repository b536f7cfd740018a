"""The Sphericle's report figures (through :mod:`crossval.core.figures`: Agg, one save rule).

Each figure is drawn only when the runs it needs are in the result (a user may
run a subset of the scenarios); :func:`parts` lists one part per figure (a report
draws them side by side).  Time
series longer than the figure can show are reduced
(:func:`crossval.core.figures.reduce_line`: min/max per time bin for states, the
maximum per bin for differences, said in the legend).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from analytic.sphericle import linear as lin
from crossval.core.drawing import FigurePart
from crossval.core.figures import floor, legend_below, max_envelope, new_figure, reduce_line, sampled_ticks, save

from . import convergence
from .comparisons import orientation_errors, states
from .scenarios import TRACK_AIM, TRACK_WINDOW
from .sides import ANALYTIC, KINEMATIC, LINEAR, MUJOCO, PRINTED_N, SMALL

NU_LABELS = ("w_sx", "w_sy", "w_uy", "w_uz")


def _runs(result, scenario: str) -> dict:
    res = result.scenarios.get(scenario)
    return res.runs if res is not None else {}


def _sweep(result) -> tuple[np.ndarray, np.ndarray]:
    """(timesteps [s], 8-s track errors [m]) of the turning run's timestep sweep, sorted by timestep."""
    tu = _runs(result, "turning")
    if ANALYTIC not in tu or MUJOCO not in tu:
        return np.array([]), np.array([])
    sweep = result.scenarios["turning"].scenario
    i8 = min(int(round(TRACK_WINDOW / sweep.hold_period)), len(tu[ANALYTIC].time) - 1)
    dts, errs = convergence.points(tu[ANALYTIC], tu[MUJOCO], tu, i8)
    if len(dts) < 2:
        return np.array([]), np.array([])
    order = np.argsort(dts)
    return np.array(dts)[order], np.array(errs)[order]


def names(result) -> list[str]:
    """The figures :func:`figures` writes for this result (the runs each needs are there)."""
    tu, st = _runs(result, "turning"), _runs(result, "straight")
    out = []
    if ANALYTIC in tu and MUJOCO in tu:
        out += ["sphericle_track.png", "sphericle_nu.png", "sphericle_diff.png"]
    if len(_sweep(result)[0]) >= 2:
        out.append("sphericle_convergence.png")
    if LINEAR in st and SMALL in st:
        out.append("sphericle_longitudinal.png")
    return out


def parts(result) -> list[FigurePart]:
    """The figures :func:`names` plans, each a part (drawn side by side by a report)."""
    tu, kk, st = _runs(result, "turning"), _runs(result, "kinematic"), _runs(result, "straight")
    planned = names(result)
    out = []
    if "sphericle_track.png" in planned:
        out += [FigurePart.one(track, tu, kk), FigurePart.one(quasi_velocities, tu),
                FigurePart.one(differences, tu)]
    if "sphericle_convergence.png" in planned:
        dts, errs = _sweep(result)
        out.append(FigurePart.one(convergence_figure, result, dts, errs))
    if "sphericle_longitudinal.png" in planned:
        out.append(FigurePart.one(longitudinal, st, result.params))
    return out



def track(tu: dict, kk: dict, out_dir: Path) -> str:
    """The contact point on the floor: turning (and printed N), slow run (kinematic model)."""
    fig, ax = new_figure(size=(6, 5))
    ax.plot(tu[ANALYTIC]["xy"][:, 0], tu[ANALYTIC]["xy"][:, 1], "k-", lw=2.5, label="analytic (dynamic)")
    ax.plot(tu[MUJOCO]["xy"][:, 0], tu[MUJOCO]["xy"][:, 1], "r--", lw=1.2, label="MuJoCo")
    if PRINTED_N in tu:
        ax.plot(tu[PRINTED_N]["xy"][:, 0], tu[PRINTED_N]["xy"][:, 1], ":", color="gray", lw=1.2,
                label="analytic with the printed N (8 s)")
    if KINEMATIC in kk and MUJOCO in kk:
        ax.plot(kk[KINEMATIC]["xy"][:, 0], kk[KINEMATIC]["xy"][:, 1], "b-", lw=2.5, alpha=0.5,
                label="kinematic model (slow run)")
        ax.plot(kk[MUJOCO]["xy"][:, 0], kk[MUJOCO]["xy"][:, 1], "c--", lw=1.2, label="MuJoCo (slow run)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.axis("equal")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Contact point on the floor")
    return save(fig, out_dir, "sphericle_track.png")


def quasi_velocities(tu: dict, out_dir: Path) -> str:
    """The turning run's quasi-velocities on both sides."""
    fig, axs = new_figure(4, 1, size=(7, 9.4), hgap=0.55)
    a, m = tu[ANALYTIC], tu[MUJOCO]
    for i, ax in enumerate(axs):
        ax.plot(*reduce_line(a.time, a["nu"][:, i]), "k-", lw=2.2, label="analytic")
        ax.plot(*reduce_line(m.time, m["nu"][:, i]), "r--", lw=1.0, label="MuJoCo")
        ax.set_ylabel(f"{NU_LABELS[i]} [rad/s]")
        ax.set_xlabel("time [s]", labelpad=1)
    axs[0].legend(fontsize=8, loc="lower left")
    axs[0].set_title("Turning scenario: quasi-velocities nu")
    return save(fig, out_dir, "sphericle_nu.png")


def differences(tu: dict, out_dir: Path) -> str:
    """|analytic - MuJoCo| of the turning run on log scales, one unit per panel, with our track aim."""
    fig, (ax_x, ax_w, ax_o) = new_figure(3, 1, size=(7, 8.4), hgap=0.75, bottom=0.95)
    a, m = tu[ANALYTIC], tu[MUJOCO]
    sa, sm = states(a), states(m)
    es, eu = orientation_errors(sa, sm)
    panels = ((ax_x, "floor track |Δxy| [m]", (("track", np.hypot(*(sa[:, :2] - sm[:, :2]).T), "C0"),)),
              (ax_w, "|Δ rate| [rad/s]", (("shell w_sx, w_sy", np.abs(sa[:, 10:12] - sm[:, 10:12]).max(1), "C1"),
                                          ("cart w_uy, w_uz", np.abs(sa[:, 12:14] - sm[:, 12:14]).max(1), "C2"))),
              (ax_o, "orientation error [rad]", (("shell", es, "C3"), ("cart", eu, "C4"))))
    for ax, ylabel, lines in panels:
        notes = []
        for lab, d, colour in lines:
            t, e, note = max_envelope(a.time, floor(d))
            ax.semilogy(t, e, color=colour, label=lab)
            notes += [note.strip()] if note and note.strip() not in notes else []
        ax.set_ylabel(ylabel + ("\n" + " ".join(notes) if notes else ""), fontsize=9)
        ax.set_xlabel("time [s]", labelpad=1)
        ax.grid(True, which="both", alpha=0.3)
    ax_x.axhline(TRACK_AIM.limit, color="k", ls=":", lw=1.0, label=f"our aim {TRACK_AIM.limit:g} m")
    for ax in (ax_x, ax_w, ax_o):
        legend_below(ax, ncol=2, gap_in=0.42)
    ax_x.set_title("Turning: analytic - MuJoCo")
    return save(fig, out_dir, "sphericle_diff.png")


def convergence_figure(result, dts: np.ndarray, errs: np.ndarray, out_dir: Path) -> str:
    """The 8-s track error against the MuJoCo timestep, with first order and the aim."""
    order = next((r.value for r in result.records if r.metric == "convergence_order"), float("nan"))
    fig, ax = new_figure(size=(5.4, 4.4), top=0.15, bottom=0.65)
    ax.loglog(dts, errs, "o-", label=f"track error, first 8 s (slope {order:.2f})")
    ax.loglog(dts, errs[-1] * dts / dts[-1], "k:", label="first order")
    ax.axhline(TRACK_AIM.limit, color="r", ls="--", lw=0.8, label=f"our aim {TRACK_AIM.limit:g} m")
    sampled_ticks(ax.xaxis, dts)
    ax.tick_params(axis="x", labelsize=8)
    ax.set_xlabel("MuJoCo timestep [s]")
    ax.set_ylabel("max track difference [m]")
    ax.legend(fontsize=8, loc="upper left")
    return save(fig, out_dir, "sphericle_convergence.png")


def longitudinal(st: dict, params, out_dir: Path) -> str:
    """The small straight pulse on the twin and on the linear longitudinal model."""
    ms = st[SMALL]
    xi_mj = lin.longitudinal_state(ms["xy"], ms["cart_quat"], ms["nu"], params)
    xi_lin = st[LINEAR]["xi"]
    rho = params.shell_radius
    fig, axs = new_figure(2, 1, size=(7, 5.6), top=0.15, hgap=0.6)
    axs[0].plot(*reduce_line(ms.time, xi_mj[:, 0] * rho), "r-", label="MuJoCo (0.1 N pulse)")
    axs[0].plot(*reduce_line(ms.time, xi_lin[:, 0] * rho), "k--", label="linear longitudinal")
    axs[0].set_ylabel("x [m]")
    axs[0].set_xlabel("time [s]", labelpad=1)
    axs[0].legend(fontsize=8, loc="upper left")
    axs[1].plot(*reduce_line(ms.time, xi_mj[:, 0] - xi_mj[:, 1]), "r-")
    axs[1].plot(*reduce_line(ms.time, xi_lin[:, 0] - xi_lin[:, 1]), "k--")
    axs[1].set_ylabel("cart pitch beta [rad]")
    axs[1].set_xlabel("time [s]")
    return save(fig, out_dir, "sphericle_longitudinal.png")
