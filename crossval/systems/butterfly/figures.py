"""The butterfly's figures: the outline with both sides' ball-centre paths, and per scenario the
frame angle, arc length, spin and normal force of model 1 and MuJoCo with their differences.

The rolling models are drawn only up to N = 0 (the model's predicted loss of contact).  Long
lines are reduced to what the figure can show (:func:`crossval.core.figures.reduce_line`): the
time series keep each time bin's minimum and maximum, the differences their maximum per bin
(said under the y label).
"""
from __future__ import annotations


import numpy as np

from crossval.core.drawing import FigurePart
from crossval.core.figures import floor, max_envelope, new_figure, reduce_line, save

from .comparisons import lowpass
from .window import events

COLOURS = {"contact_loss": "m", "pd_turn": "g", "pulse": "r"}


def parts(result) -> list[FigurePart]:
    """The outline figure and one figure per scenario, each a part (drawn side by side by a report)."""
    params = result.params
    evs = {name: events(params, res.scenario, res.runs) for name, res in result.scenarios.items()}
    out = [FigurePart.one(_outline, params, result, evs)]
    for name, res in result.scenarios.items():
        out.append(FigurePart.one(_scenario, params, name, res.runs, evs[name]))
    return out



def _outline(params, result, evs, out_dir) -> str:
    o = params.outline
    beta = np.linspace(-np.pi, np.pi, 2000)
    fig, ax = new_figure(1, 2, size=(11, 5.4), wgap=0.9, bottom=1.1)
    c, pth = o.contact_point(beta), o.centre_path(beta)
    for a in ax:
        a.plot(c[:, 0], c[:, 1], "k-", lw=1, label="outline delta(beta)")
        a.plot(pth[:, 0], pth[:, 1], "b-", lw=0.8, label="exact ball-centre path")
    for name, res in result.scenarios.items():
        col = COLOURS.get(name, "k")
        ev, mj = evs[name], res.runs["mujoco"]
        n, w = ev.n, ev.window
        th, xz = mj["theta"][:n], mj["ball_xz"][:n]
        pf = np.column_stack([np.cos(th) * xz[:, 0] - np.sin(th) * xz[:, 1],
                              np.sin(th) * xz[:, 0] + np.cos(th) * xz[:, 1]])   # R(theta)^T P
        p1 = o.centre_path(res.runs["model1"]["beta"][:n])
        for a in ax:
            a.plot(pf[w, 0], pf[w, 1], col + ".", ms=2, label=f"MuJoCo {name}")
            a.plot(p1[w, 0], p1[w, 1], col + "-", lw=0.6, label=f"model 1 {name}")
    ax[0].set_aspect("equal")
    ax[0].set_title("in the frame")
    ax[1].set_xlim(-0.06, 0.06)
    ax[1].set_ylim(0.07, 0.095)
    ax[1].set_title("zoom on the upper dip")
    for a in ax:
        a.set_xlabel("x in the frame [m]")
        a.set_ylabel("z in the frame [m]")
    handles, labels = ax[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    return save(fig, out_dir, "butterfly_outline.png")


#: the left panels' quantities: (label, unit) and the right panels' differences of them
QUANTITIES = (("frame angle", "rad"), ("ball-centre arc length s_p", "m"), ("ball spin", "rad/s"),
              ("normal force, low-passed", "N"))


def _scenario(params, name, runs, ev, out_dir) -> str:
    o, n, w, T = params.outline, ev.n, ev.window, ev.time
    m1, mj = runs["model1"], runs["mujoco"]
    fig, ax = new_figure(4, 2, size=(10, 11), top=0.45, bottom=0.55, left=0.85, wgap=1.0,
                         hgap=0.6)                       # 1100 x 1210 pixels at the core DPI
    series = [(m1["theta"][:n], mj["theta"][:n]),
              (o.centre_path_arc_length(m1["beta"][:n]), o.centre_path_arc_length(mj["beta"][:n])),
              (m1["spin"][:n], mj["spin"][:n]),
              (lowpass(m1["mean_normal_force"][:n]), lowpass(mj["mean_normal_force"][:n]))]
    alive = T <= ev.t_N0                     # the rolling models end where N reaches zero
    for i, ((quantity, unit), (a1, am)) in enumerate(zip(QUANTITIES, series)):
        left = ax[i, 0]
        if i == 3:
            left.plot(*reduce_line(T, mj["normal_force"][:n]), color="0.8", lw=0.5,
                      label="MuJoCo instantaneous")
        left.plot(*reduce_line(T[alive], a1[alive]), "b-", label="model 1")
        left.plot(*reduce_line(T, am), "r--", label="MuJoCo")
        if i == 3:
            _force_extras(left, runs, ev, alive)
        left.set_ylabel(f"{quantity} [{unit}]", fontsize=8)
        left.set_xlabel("time [s]", fontsize=8, labelpad=1)
        left.axvline(ev.t_window, color="k", ls=":", lw=0.8)
        d = np.abs(am - a1)
        ok = w & np.isfinite(d)
        td, dd, note = max_envelope(T[ok], floor(d[ok]))
        ax[i, 1].semilogy(td, dd, "k-", lw=0.7, label=quantity.split(",")[0])
        ax[i, 1].set_ylabel(f"|Δ {quantity}| [{unit}]" + (f"\n{note.strip()}" if note else ""), fontsize=8)
        ax[i, 1].set_xlabel("time in the comparison window [s]", fontsize=8, labelpad=1)
    e = np.linalg.norm(mj["ball_xz"][:n] - m1["ball_xz"][:n], axis=1)
    ax[1, 1].semilogy(*max_envelope(T[w], floor(e[w]))[:2], "m-", lw=0.7, label="ball position")
    ax[1, 1].set_ylabel(ax[1, 1].get_ylabel().replace("|Δ ball-centre arc length s_p|",
                                                      "|Δ arc length s_p|, |Δ ball position|"), fontsize=8)
    ax[1, 1].legend(fontsize=7, loc="lower right")
    ax[0, 0].legend(fontsize=7, loc="upper left")
    ax[3, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle(f"butterfly {name}: MuJoCo against model 1 (dotted line: end of the comparison window)")
    return save(fig, out_dir, f"butterfly_{name}.png")


def _force_extras(ax, runs, ev, alive):
    """Model 2's multiplier (or model 1's force in quick mode), the sliding phase, hop onset."""
    ax.plot(*reduce_line(ev.time[alive], ev.N[alive]), "g:", label=f"{ev.force_source} (contact force)")
    slide = runs.get("sliding")
    if slide is not None and slide.meta.get("started"):
        k = slide.meta["k_start"]
        ax.plot(*reduce_line(slide.time[k:], slide["normal_force"][k:]), "c-", lw=1, label="sliding phase")
    ax.axhline(0, color="k", lw=0.5)
    if np.isfinite(ev.t_hop):
        ax.axvline(ev.t_hop, color="m", ls="--", lw=0.8, label="vertex hops from")
