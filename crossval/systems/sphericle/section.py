"""The Sphericle's report section: protocol, parameters, explanations, figures, headlines.

The case and errata tables are rendered by the core from the records; this
prose holds what only the Sphericle can say.
"""
from __future__ import annotations

from crossval.core.contract import Headline, SectionText
from crossval.core.resources import display_path

from .figures import names as figure_names
from .premises import PREMISE
from .scenarios import NAME, PERIOD, TRACK_AIM
from .sides import ANALYTIC, KINEMATIC, MUJOCO, RICHARDSON

FIGURES = {"sphericle_track.png": "Contact point on the floor (turning, printed N, slow run)",
           "sphericle_nu.png": "Turning: quasi-velocities",
           "sphericle_diff.png": "Turning: analytic - MuJoCo",
           "sphericle_convergence.png": "Track error against the MuJoCo timestep",
           "sphericle_longitudinal.png": "Small pulse against the linear longitudinal model"}


def _find(records, scenario, reference, candidate, metric):
    return next((r for r in records if (r.scenario, r.reference, r.candidate, r.metric)
                 == (scenario, reference, candidate, metric)), None)


#: scenario -> (reference, candidate, metric, quantity, unit): each headline is the scenario's raw
#: twin against the analytic model over the whole run (the Richardson records are cases)
HEADLINES = {
    "turning": (ANALYTIC, MUJOCO, "track_max_abs_m", "floor track of the contact point, max |Δ| dynamic "
                "model vs twin", "m"),
    "straight": (ANALYTIC, MUJOCO, "shell_x_max_abs_m", "shell position, max |Δ| dynamic model vs twin", "m"),
    "kinematic": (KINEMATIC, MUJOCO, "track_max_abs_m", "floor track, max |Δ| kinematic model (eq. 3) vs twin",
                  "m"),
    "free_swing": (ANALYTIC, MUJOCO, "track_max_abs_m", "floor track, max |Δ| dynamic model vs twin", "m"),
}

#: the reason of the integrator-bound anchors (the paper gives no numbers)
BOUND_REASON = ("the paper prints no numbers: our aim is the twin's own first-order integrator error on this "
                "run (1.5 x the step-doubling estimate |obs(2 dt) - obs(dt)|) plus the contact penetration's "
                "floor, so a modelling error larger than the integrator's shows")


def headlines(result) -> list[Headline]:
    """One landing-table row per scenario that ran: the whole run, raw, against its anchor."""
    out = []
    for scenario, (ref, cand, metric, quantity, unit) in HEADLINES.items():
        r = _find(result.records, scenario, ref, cand, metric)
        if r is None:
            continue
        duration = result.scenarios[scenario].scenario.t_final
        if scenario == "turning":
            out.append(Headline.of(r, quantity, unit, f"our aim: ≤ {TRACK_AIM.limit:g} m", "aim", duration,
                                   reason=TRACK_AIM.reason))
        elif scenario == "kinematic":
            out.append(Headline.of(r, quantity, unit, f"our aim: ≤ {r.tolerance:.3g} m, 1.5 x ρ x the cart's "
                                   "largest tilt", "aim", duration, reason="the kinematic model ignores the "
                                   "cart's tilt, which moves the contact point by up to ρ x tilt; the "
                                   "tilt-corrected comparison is a case"))
        else:
            out.append(Headline.of(r, quantity, unit, f"our aim: ≤ {r.tolerance:.3g} m, the integrator's error "
                                   "bound on this run", "aim", duration, reason=BOUND_REASON))
    return out


def _parameters(p) -> list[str]:
    ix, iy, iz = p.cart_inertia
    return ["| rho [m] | M_s [kg] | I_s [kg m²] | M_u [kg] | h [m] | I_ux, I_uy, I_uz [kg m²] | g [m/s²] "
            "| kv [N m s/rad] |",
            "|---|---|---|---|---|---|---|---|",
            f"| {p.shell_radius:g} | {p.shell_mass:g} | {p.shell_inertia:g} | {p.cart_mass:g} | "
            f"{p.com_offset:g} | {ix:g}, {iy:g}, {iz:g} | {p.gravity:g} | {p.side_slip_damping:g} |"]


def _findings(result) -> list[str]:
    recs = result.records
    out = []
    track = _find(recs, "turning", ANALYTIC, MUJOCO, "track_max_abs_m")
    track8 = _find(recs, "turning", ANALYTIC, MUJOCO, "track_8s_max_abs_m")
    order = _find(recs, "turning", ANALYTIC, "mujoco(dt sweep)", "convergence_order")
    if track is not None:
        text = (f"Turning scenario: the floor tracks agree to {track.value:.2g} m over the whole run "
                f"({'meets' if track.passed else 'misses'} our {TRACK_AIM.limit:g} m aim"
                + (f"; {track8.value:.2g} m over the first 8 s, where the aim was first stated" if track8 else "")
                + ")")
        if order is not None:
            text += (f"; the difference is first order in the MuJoCo timestep (slope {order.value:.2f}), i.e. "
                     "integrator error, not modelling")
        out += [text + ".", ""]
    rich = [r for r in recs if r.candidate == RICHARDSON and r.tolerance]
    if rich:
        worst = max(rich, key=lambda r: r.value / r.tolerance)
        out += [f"Sharp check: the analytic model against the dt -> 0 (Richardson) extrapolation 2 MuJoCo(dt) - "
                f"MuJoCo(2 dt), tolerance 0.1 x step-doubling estimate + 1.5 x contact floor: "
                f"{sum(r.passed for r in rich)}/{len(rich)} records pass, the closest "
                f"{worst.scenario}/{worst.metric} at {worst.value / worst.tolerance:.2f} of its tolerance. The "
                "step-doubling records (candidate mujoco) only check MuJoCo's first-order self-consistency: a "
                "model error of up to ~0.5 c dt hides in them.", ""]
    chart = _find(recs, "turning", ANALYTIC, ANALYTIC, "chart_v_max_abs_rad")
    if chart is not None:
        out += [f"The turning run's contact point passes the (u, v, psi) chart pole: max |v| = {chart.value:.6f} rad "
                "(pi/2 = 1.570796); both sides integrate global orientations (quaternions), so the chart "
                "singularity is no obstacle.", ""]
    prem = [r for r in recs if r.reference == PREMISE]
    if prem:
        outside = [f"{r.scenario}/{r.metric}" for r in prem if r.verdict == "outside"]
        out += ["Premises of the analytic model judged on the twin's runs (floor contact kept, friction inside "
                "the cone, rolling without slip, side slip of the cart within its bound): "
                + (f"{len(prem)} of {len(prem)} inside." if not outside else
                   f"**outside** in {', '.join(outside)}: those runs leave the analytic model."), ""]
    return out


def section(result) -> SectionText:
    """The prose (markdown, no case tables) and the headlines."""
    from .system import CITATION
    paths = ", ".join(f"`{display_path(p)}`" for p in result.mjcfs)
    lines = [f"Source: {CITATION}. MJCF: {paths}. The paper gives no numbers: the parameters are ours, "
             "read from the MJCF.", "", "### Parameters (read from the MJCF)", ""] + _parameters(result.params) + [
        "", "### Protocol", "",
        "* **Analytic side.** Our own derivation (two symbolic routes, Kane in rotation-matrix form and "
        "Lagrange in the paper's coordinates with S^T projection, agreeing to round-off), with the COM offset h "
        "and a full diagonal cart inertia; orientations integrated as quaternions (DOP853, rtol 1e-10, restarted "
        "at every hold instant; the right-hand side generated from the derivation as compiled code).",
        "* **MuJoCo side.** Frictional condim-4 contact with noslip for rolling without slip or spin; the cart on "
        "a ball joint at the shell centre, its no-side-slip constraint a per-axis damper "
        f"(kv = {result.params.side_slip_damping:g} N m s/rad) on the ball joint's x axis under implicitfast. "
        "Each run starts after a 0.2 s zero-input settle, with the damper preloaded at its steady side-slip rate; "
        "every step's state and floor contact force are recorded (mujoco.rollout and a contact sensor, a "
        "measurement device of the MJCF).",
        f"* **Inputs.** One law object feeds both sides: zero-order hold, {PERIOD:g} s periods, open-loop signals "
        "sampled at the period midpoints.",
        "* **Tolerances.** dt-limited comparisons are judged against 1.5 x (step-doubling estimate |obs(2dt) - "
        "obs(dt)| + contact floor), and sharply against the Richardson-extrapolated twin 2 obs(dt) - obs(2dt) with "
        "0.1 x the estimate + 1.5 x the contact floor (delta/rho of the accumulated motion); our track aim "
        f"({TRACK_AIM.limit:g} m over the whole turning run) stays fixed: " + TRACK_AIM.reason + ".", ""] + _findings(result)
    lines += ["### Figures", ""]
    for f in figure_names(result):
        lines += [f"![{FIGURES[f]}]({f})", ""]
    return SectionText("\n".join(lines), headlines(result))
