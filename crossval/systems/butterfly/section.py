"""The butterfly's report section: protocol, parameters, the system-specific explanations and
the headlines. The case and errata tables are rendered by the core from the records."""
from __future__ import annotations

import numpy as np

from crossval.core import markdown as md
from crossval.core.contract import Headline, SectionText
from crossval.core.records import Tolerance
from crossval.core.resources import display_path

from . import scenarios as S
from .scenarios import FORCE_BOX, FORCE_PASSES, PERIOD, SUBSTEPS
from .window import events

#: scenario -> (metric of the headline, quantity, unit, anchor): each a whole-run figure on the raw
#: signal; the windowed and filtered figures the aims were first judged on are cases
HEADLINES = {
    "pulse": ("ball_position_whole_run_max_abs_m", "ball position, max |Δ| MuJoCo vs model 1", "m",
              "our aim: ≤ 2e-5 m"),
    "pd_turn": ("normal_force_whole_run_raw_max_rel_ratio",
                "normal force, max relative |Δ| MuJoCo vs model 1 where model 1's N > m g/2", "1",
                "our aim: ≤ 0.01 (1 %)"),
    "contact_loss": ("normal_force_whole_run_raw_max_rel_ratio",
                     "normal force, max relative |Δ| MuJoCo vs model 1 where model 1's N > m g/2", "1",
                     "our aim: ≤ 0.01 (1 %)"),
}

def section(result) -> SectionText:
    p = result.params
    evs = {name: events(p, res.scenario, res.runs) for name, res in result.scenarios.items()}
    lines = [f"Source: {result.system.citation}. Twin: {', '.join(display_path(m) for m in result.mjcfs)}.", ""]
    heads = _headlines(result)
    lines += _protocol(result) + _aims(heads, result) + _parameters(p) + _explanations(p) + _traction(p, evs)
    lines += _events(evs)
    return SectionText("\n".join(lines), heads)


def _aims(heads, result) -> list[str]:
    """What the headlines say against our aims, and what the cases judge instead."""
    missed = [h for h in heads if h.met is False]
    out = ["**Our aims, whole run and raw.** " + "; ".join(
        f"{h.scenario}: {h.value:.3g} {'' if h.unit == '1' else h.unit} against {h.tolerance:g}"
        f" ({'meets' if h.met else 'misses'} it, margin {h.margin:.3g})".replace("  ", " ") for h in heads) + "."]
    if missed:
        windows = {r.scenario: r for res in result.scenarios.values() for r in res.records
                   if r.metric == "normal_force_max_rel_ratio" and r.candidate == "mujoco"}
        out.append("The raw normal force misses the 1 % aim: the twin's plates are chains of capsules, and "
                   "its instantaneous contact force carries an impact at every crease the ball crosses and, "
                   "past the vertex-hop onset, the hops themselves; the model's force is smooth. What the "
                   "1 % aim was first judged on is a case, labelled with its window and filter: "
                   + "; ".join(f"{n} {r.value:.3g} ({r.note.split('; ')[-1]}, {FORCE_PASSES} x {FORCE_BOX} ms "
                               "moving average on both sides)" for n, r in windows.items()) + ".")
    return [" ".join(out), ""]


def _protocol(result) -> list[str]:
    sc = [f"`{n}` ({r.scenario.description}, {r.scenario.t_final:g} s)" for n, r in result.scenarios.items()]
    return ["**Protocol.** One held-input law feeds every side: zero-order hold over "
            f"{PERIOD * 1e3:g} ms periods (open-loop signals sampled at the period's middle, the PD law on "
            "the state at the period's start); MuJoCo steps the twin 10 times per period, models 1 and 2 "
            f"integrate RK4 with {SUBSTEPS} steps per period. Scenarios: " + "; ".join(sc) + ".", ""]


def _parameters(p) -> list[str]:
    rows = [["outline delta(beta) = a - b cos 2 beta", f"a = {p.outline_a:g} m, b = {p.outline_b:g} m"],
            ["ball radius R, half-distance of the contact lines d", f"{p.ball_radius:g} m, {p.half_distance:g} m"],
            ["rolling radius rho = sqrt(R^2 - d^2)", f"{p.rho:.6f} m"],
            ["ball mass, inertia about +y", f"{p.ball_mass:g} kg, {p.ball_inertia:.4g} kg m^2"],
            ["frame inertia about the hinge, damping", f"{p.frame_inertia:g} kg m^2, {p.frame_damping:g} N m s/rad"],
            ["friction mu (ball/edges, MuJoCo's max rule)", f"{p.friction:g}"],
            ["plate edges", f"{p.n_pieces} capsules per plate, radius {p.edge_radius:g} m, "
                            f"ends {p.edge_error:.1e} m off the stated outline"],
            ["vertex-arc radius rho' = rho (1 + r_e/R)", f"{p.vertex_arc_radius * 1e3:.3f} mm"]]
    return ["**Parameters** (read from the MJCF):", ""] + md.table(["quantity", "value"], rows) + [""]


def _explanations(p) -> list[str]:
    return [
        "**Rolling term.** The no-slip condition gives rho (omega_b - theta') = d s_p/dt with s_p the arc "
        "length of the *ball-centre path*; the variant with the outline arc length omits the turning of "
        "the normal (coin-rotation paradox). MuJoCo confirms it dynamically: model 1 with the outline term "
        "misses MuJoCo's ball by millimetres (record model1:outline-rule); kinematically, MuJoCo's spin "
        "follows the centre-path rule (spin_rule_rms; that residual is -slip/rho by construction).", "",
        "**Comparison window** (every judged record): rolling with margin on both sides "
        "(N > m g/2, |T| < mu (R/rho) N/2), no sustained contact loss or slip in MuJoCo, and no vertex hops "
        "(N > m v^2/rho'): the 1 % force aim is judged up to the onset of the vertex-hop regime; beyond it "
        "the force is reported, unjudged. Normal force: both sides' 1 ms impulse means through the same "
        f"low-pass ({FORCE_PASSES} passes of a centred {FORCE_BOX} ms moving average), where N > m g/2.", "",
        "**Premises** (records with reference scenario_premise; a failure is *outside* the model, not a "
        "disagreement): the model's N > 0.1 m g, its traction within the cone |T| < mu (R/rho) N, and the "
        "twin without 5 ms of lost contact or of slip above 1e-4 m/s. They are judged up to the aim window "
        "and the vertex-hop onset; for pd_turn and contact_loss, which are *designed* to lose contact, only "
        "up to the model's force/traction margin, which comes before the predicted loss, so the designed "
        "loss is not outside the model. In these runs the premise window equals the comparison window.", "",
        "**Contact time constant.** A file whose contact time constant solref[0] is below 2 x timestep "
        "(MuJoCo's own safety limit, under which it silently runs 2 x timestep) is refused as outside the "
        "model; the tolerances were measured at exactly 2 x timestep.", ""]


def _traction(p, evs) -> list[str]:
    out = ["**Traction limit: a modelling choice.** The two contacts are tilted atan(d/rho) = "
           f"{np.degrees(np.arctan(p.half_distance / p.rho)):.0f} deg out of the plane, and how much lateral "
           "friction the wedge they form carries is statically indeterminate. The model assumes none: "
           f"|T| <= mu (R/rho) N (mu R/rho = {p.traction_limit:.3f}). The largest traction rigid statics admits is "
           "mu (R/rho) N / sqrt(1 - (mu d/rho)^2) for mu < rho/d "
           f"= {p.jam_friction:.3f}; for mu >= rho/d the wedge jams and there is no bound."]
    for name, ev in evs.items():
        if not np.isfinite(ev.t_slip_model):
            continue
        if np.isfinite(p.rigid_body_traction_limit):
            alt = (f"{ev.t_slip_rigid:.3f} s with the rigid-body bound "
                   f"(|T|/N = {p.rigid_body_traction_limit:.3f})")
        else:
            alt = (f"no rigid-body bound at mu = {p.friction:g} (jammed wedge): rolling may last until the "
                   f"rolling model's N = 0 at {ev.t_N0:.3f} s")
        out.append(f"{name}: slip onset {ev.t_slip_model:.3f} s with zero lateral friction; {alt}.")
    return [" ".join(out), ""]


def _events(evs) -> list[str]:
    rows = [[n, f"{ev.t_window:.3f} ({ev.window_limit})", f"{ev.t_slip_model:.3f}", f"{ev.t_N0:.3f}",
             f"{ev.t_slide_N0:.3f}", f"{ev.t_liftoff_mj:.3f}"] for n, ev in evs.items()]
    return ["**Contact events** [s] (inf: not within the run). Slip onset with zero lateral friction "
            f"(|T| = mu R/rho N, {next(iter(evs.values())).force_source}'s forces); N = 0 of the rolling model "
            "and of the sliding phase (kinetic friction mu R/rho N, also without lateral friction, from that "
            "onset); MuJoCo's lift-off "
            "(first 5 ms without ball contact). Past hop onset the twin's ball flies between the chain's "
            "vertices, so its lift-off is resolved only to about 20 ms.", ""] + md.table(
        ["scenario", "window end (ended by)", "slip onset, zero lateral friction", "N = 0 rolling",
         "N = 0 sliding", "MuJoCo lift-off"], rows) + [""]


def _headlines(result) -> list[Headline]:
    """One headline per scenario: its figure over the whole run, raw, against our aim."""
    out = []
    for name, res in result.scenarios.items():
        metric, quantity, unit, anchor = HEADLINES.get(name, HEADLINES["pulse"])
        rec = next((r for r in res.records if r.metric == metric and r.reference == "model1"
                    and r.candidate == "mujoco"), None)
        if rec is None:
            continue
        position = metric.startswith("ball_position")
        aim = Tolerance(S.POSITION.limit if position else S.FORCE_REL.limit,
                        S.POSITION_AIM if position else S.FORCE_AIM)
        out.append(Headline.of(rec, quantity, unit, anchor, "aim", res.scenario.t_final, tolerance=aim))
    return out
