"""The shell pendulum's report section: protocol, parameters, figures and headlines."""
from __future__ import annotations

from crossval.core.contract import Headline, SectionText
from crossval.core.resources import display_path

from analytic.shell_pendulum.simulate import ODE45, TIGHT

from .scenarios import PAPER_POSITION_FIGURE, SYSTEM
from .sides import REFERENCE


def _fmt(v: float) -> str:
    return f"{v:.3g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"


def headlines(result) -> list[Headline]:
    """Per scenario: the worst MuJoCo twin's ball-position difference to analytic C, whole run, raw.

    The paper printed its Matlab-vs-Adams figure for the open loop (Fig. 2 B); holding the closed
    loop to it too is our choice, so that anchor is an aim.
    """
    out = []
    for name, res in result.scenarios.items():
        recs = [r for r in res.records if r.reference == REFERENCE
                and r.candidate.startswith("mujoco") and r.metric == "ball_position_max_abs_m"]
        if not recs:
            continue
        worst = max(recs, key=lambda r: r.value)
        paper = name == "open_loop"
        anchor = (f"the paper's Matlab-vs-Adams figure (Fig. 2 B): < {PAPER_POSITION_FIGURE:g} m" if paper
                  else f"our aim: the paper's open-loop figure, < {PAPER_POSITION_FIGURE:g} m")
        reason = ("the paper's own agreement between its Matlab model and its Adams model" if paper else
                  "the paper compares Matlab and Adams only in open loop; a closed loop that tracks the "
                  "same rate should agree as well")
        out.append(Headline.of(worst, f"ball position, max |Δ| of the worst MuJoCo twin "
                               f"(the {worst.candidate.removeprefix('mujoco_')} one) to analytic C", "m", anchor, "paper" if paper else "aim",
                               res.scenario.t_final, reason=reason))
    return out


def _convergence_md(points, orders, fig: str) -> list[str]:
    rk4 = [p for p in points if p.integrator == "RK4"]
    follows = all(p.error <= 2 * p.device for p in rk4)
    return [
        "### Convergence in the MuJoCo timestep (planar twin, open loop)",
        "",
        "| integrator | dt [s] | ball position error [m] | coupling violation [m] |",
        "|---|---|---|---|",
    ] + [f"| {p.integrator} | {p.timestep:g} | {p.error:.3e} | {p.device:.3e} |" for p in points] + [
        "",
        "Observed order (least-squares slope of log error against log dt): "
        + ", ".join(f"{k} {v:.2f}" for k, v in orders.items()) + ". "
        + ("The RK4 error stays within twice the rolling coupling's violation at every step, "
           "and the violation scales as dt² when the coupling stiffness is scaled with the step "
           "(sqrt(k) dt fixed): the device, not RK4's fourth-order error, sets the RK4 curve."
           if follows else "The RK4 error is not explained by the coupling violation alone."),
        "",
        f"![convergence]({fig})",
        "",
    ]


def section(result, figs: list[str] | None = None) -> SectionText:
    """Prose of the section (the case and errata tables are rendered by the core)."""
    figs = figs if figs is not None else ["fig2_open_loop.png", "fig3_closed_loop.png", "convergence.png"]
    p = result.params
    records = result.records
    ol = result.scenarios.get("open_loop")
    settle = ol.runs.get("mujoco_contact") if ol else None
    settle = settle.meta.get("settle") if settle else None
    head = {r.candidate: r.value for r in records
            if r.scenario == "open_loop" and r.metric == "ball_position_max_abs_m"
            and r.reference == REFERENCE}
    formulations = [v for k, v in head.items() if k.startswith("analytic_")
                    and k != "analytic_excess" and "ode45" not in k]
    route = max((r.value for r in records if r.metric == "energy_max_rel_diff"), default=float("nan"))
    disagree = [e for e in result.checks.errata if e.verdict == "erratum"]
    lines = [
        f"Source: {result.system.citation} MJCF: "
        + ", ".join(f"`{display_path(m)}`" for m in result.mjcfs) + ".",
        "",
    ]
    if head:
        lines += [
            "Open loop, max ball-position difference to analytic C: "
            + ", ".join(f"{k} {_fmt(v)} m" for k, v in head.items() if k.startswith("mujoco"))
            + (f"; excess vs correct {_fmt(head['analytic_excess'])} m" if "analytic_excess" in head else "")
            + f" (paper's Matlab-vs-Adams figure: < {PAPER_POSITION_FIGURE:g} m)."
            + (f" The six formulations agree to {_fmt(max(formulations))} m." if formulations else ""),
            "",
        ]
    lines += [
        "### Parameters (read from the MJCF)",
        "",
        "| M1 [kg] | M2 [kg] | R [m] | e [m] | J1 [kg m²] | J2 [kg m²] | c1 [N m s/rad] | c2 [N m s/rad] | g [m/s²] |",
        "|---|---|---|---|---|---|---|---|---|",
        "| " + " | ".join(f"{v:g}" for v in p.as_tuple()) + " |",
        "",
    ]
    lines += _protocol(settle)
    lines += [
        "### Figures",
        "",
    ]
    lines += [f"![{f}]({f})\n" for f in figs if not f.startswith("convergence")]
    if "convergence" in result.studies:
        points, orders = result.studies["convergence"]
        lines += _convergence_md(points, orders, "convergence.png")
    lines += [
        "### Errata: Appendix 1 against the derivation",
        "",
        f"All six formulations were derived by two routes (energies as printed, and energies "
        f"written once in the observables and mapped); the routes agree to {route:.1e} "
        "(relative, at seeded random states). "
        f"{sum(e.verdict == 'agrees' for e in result.checks.errata)} printed non-zero entries agree "
        f"with the derivation, {len(disagree)} disagree; the OCR repairs needed to read the print "
        "are listed in the errata table.",
        "",
        f"Compute time: {result.wall_s:.1f} s (simulations and checks, on a pool of {result.jobs} "
        "process(es)). Per simulation (s): "
        + ", ".join(f"{name}/{k} {t.wall_s:.2f}" for name, res in result.scenarios.items()
                    for k, t in res.runs.items()
                    if k in ("analytic_C", "analytic_C_ode45", "mujoco_planar", "mujoco_contact")) + ".",
    ]
    return SectionText("\n".join(lines), headlines(result))


def _protocol(settle) -> list[str]:
    """The protocol paragraph: identical inputs, integrators, PI sign, excess torque, devices."""
    return [
        "### Protocol",
        "",
        "* **Identical inputs.** One law object feeds both sides under a zero-order hold: "
        "open loop, the pulse is sampled at the middle of each 1 ms period; closed loop, the PI law "
        "is evaluated every 5 ms on the state measured at the sample instant. MuJoCo's ctrl is "
        "set once per period (an integer number of its steps); the analytic integrator is "
        "restarted at every period boundary with the same held value. Both sides therefore "
        "integrate the same piecewise-constant input; the 1 ms held pulse moves the ball by up to "
        "1.7e-8 m against the continuous pulse (Richardson estimate from 2 ms and 1 ms holds, "
        "checked by the tests), so feeding the analytic side the continuous pulse would by "
        "itself use up the paper's figure.",
        f"* **Integrators.** reference `{TIGHT.describe()}`; paper `{ODE45.describe()}` (Matlab "
        "ode45's method and settings, InitialStep at t = 0, later restarts from min(period, MaxStep)).",
        "* **PI sign.** tau = -(P e + I ∫e), e = -5 - ω_b: a positive motor torque rolls the ball "
        "towards negative ω_b (reaction -τ on the shell), so the sign -1 is the stable one; "
        "with +1 the loop diverges (tested).",
        "* **Excess reaction torque.** Q_excess = Q - τ ∂θ_b/∂q' in every formulation (for C the "
        "paper's Q1 = -τ, Q2 = τ); on the MuJoCo side an extra torque -τ on the shell via "
        "`xfrc_applied` (the MJCF stays the real mechanism).",
        "* **Devices.** planar: joint equality x = -R θ (solimp 0.9999, solref -4e6 -4000); "
        "contact: sphere on plane, elliptic cone, impratio 100, noslip 4, solref -1.6e7 -8000, "
        "dt 0.25 ms; the contact model settles 0.1 s at zero input before t = 0"
        + (f" (settled penetration {settle['penetration_m']:.2e} m, x drift {settle['x_drift_m']:.1e} m)"
           if settle else "") + ". The remaining contact error is the penetration p: the rolling "
        "radius is short by p/2, so the error grows with travel as L p / (2R).",
        "",
    ]
