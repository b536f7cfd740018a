"""Pendulum-driven ball robot (Ylikorpi et al.): the six unified formulations
against their MuJoCo twins.

Plugin interface used by :mod:`crossval.report` and :mod:`crossval.cli`:
``NAME``, ``DEFAULT_MODEL``, ``SCENARIOS``, :func:`run`, :func:`report`.
"""
from __future__ import annotations

import time
from pathlib import Path

import mujoco
import numpy as np

from analytic.shell_pendulum.derivation import compare_with_handbook, energy_route_mismatch
from analytic.shell_pendulum.formulations import FORMULATIONS
from analytic.shell_pendulum.handbook import OCR_FIXES
from analytic.shell_pendulum.params import REQUIRED, ROLLING_COUPLING, read_params
from crossval.signals import steps_per_period
from analytic.shell_pendulum.simulate import ODE45, TIGHT
from crossval.parallel import default_jobs
from crossval.records import CaseRecord, Erratum, ReportSection, judge

from .evaluate import Task, evaluate, load_sims
from .scenarios import SCENARIOS as _SCENARIOS
from .scenarios import SYSTEM

NAME = SYSTEM
MODELS = Path(__file__).resolve().parents[3] / "models_xml"
DEFAULT_MODEL = MODELS / "shell_pendulum.xml"
CONTACT_MODEL = MODELS / "shell_pendulum_contact.xml"
SCENARIOS = tuple(_SCENARIOS)
REQUIRED_NAMES = REQUIRED


def validate_model(model, label) -> None:
    """Raise ModelError (or OutsideAnalyticModel) if ``model`` cannot be cross-validated."""
    read_params(model, label)
    for sc in _SCENARIOS.values():
        steps_per_period(sc.hold_period, model.opt.timestep, label)


def _set_shell_radius(spec, radius: float) -> None:
    """Move every place the shell radius appears: sphere geom, body height, rolling coupling."""
    shell = spec.body("shell")
    for geom in shell.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_SPHERE:
            size = np.array(geom.size)
            size[0] = radius
            geom.size = size
    pos = np.array(shell.pos)
    pos[2] = radius
    shell.pos = pos
    coupling = spec.equality(ROLLING_COUPLING)
    if coupling is not None:
        data = np.array(coupling.data)
        data[1] = -radius
        coupling.data = data


#: derived sweep parameters (``crossval sweep shell_pendulum --set shell.radius=0.2:0.3:5``)
SWEEP_ALIASES = {"shell.radius": _set_shell_radius}


def run(model_path=None, scenario=None, *, jobs: int = 1, progress=None,
        quick: bool = False) -> list[CaseRecord]:
    """Judged records for one MJCF file (planar or contact, recognised from its joints),
    or for both bundled files when ``model_path`` is None.  ``quick`` runs only
    formulation C (and its excess variant) on the analytic side."""
    scenarios = [scenario] if scenario else list(SCENARIOS)
    if model_path is None:
        planar, contact = DEFAULT_MODEL, CONTACT_MODEL
    else:
        planar, contact = model_path, None
    results = evaluate(scenarios, planar, contact, jobs=jobs, progress=progress, quick=quick)
    return [r for res in results.values() for r in res.records]


def errata() -> tuple[list[Erratum], list[CaseRecord]]:
    """Derived vs printed entries of Appendix 1, and the energy route check, as records too."""
    rows: list[Erratum] = []
    records: list[CaseRecord] = []
    for name in FORMULATIONS:
        t0 = time.perf_counter()
        cmp = compare_with_handbook(name)
        routes = energy_route_mismatch(name)
        wall = time.perf_counter() - t0
        for c in cmp:
            if c.printed == "0" and c.derived == "0":
                continue
            rows.append(Erratum(SYSTEM, f"Appendix 1 {name})", c.entry, c.printed, c.derived,
                                "agrees" if c.agrees else "erratum",
                                f"max relative difference {c.max_rel_diff:.1e} at 25 seeded random "
                                "states" + ("" if c.agrees else "; the derived entry is used")))
        worst = max(c.max_rel_diff for c in cmp)
        records.append(judge(SYSTEM, "derivation", f"handbook_{name}", f"derived_{name}",
                             "entry_max_rel_diff", worst, 1e-12, wall,
                             note="all 18 eq.-5 entries at 25 seeded random states"))
        records.append(judge(SYSTEM, "derivation", f"printed_energies_{name}",
                             f"physical_energies_{name}", "energy_max_rel_diff",
                             max(routes.values()), 1e-12, wall,
                             note="T and V as printed vs mapped from the observables"))
    for form, printed, read in OCR_FIXES:
        rows.append(Erratum(SYSTEM, f"Appendix 1 {form}", "OCR", printed, read, "ocr-noise",
                            "typesetting/OCR artefact; the derivation agrees with the repaired "
                            "reading"))
    return rows, records


def _rel(path) -> str:
    try:
        return str(Path(path).resolve().relative_to(MODELS.parent))
    except ValueError:
        return str(path)


def _fmt(v: float) -> str:
    return f"{v:.3g}" if abs(v) >= 1e-3 or v == 0 else f"{v:.2e}"


def _case_table(records: list[CaseRecord]) -> str:
    lines = ["| scenario | reference | candidate | metric | value | tolerance | pass |",
             "|---|---|---|---|---|---|---|"]
    for r in records:
        tol = "-" if r.tolerance is None else ("≥ " if r.bound == "min" else "≤ ") + _fmt(r.tolerance)
        lines.append(f"| {r.scenario} | {r.reference} | {r.candidate} | {r.metric} | "
                     f"{_fmt(r.value)} | {tol} | "
                     f"{'-' if r.tolerance is None else 'yes' if r.passed else '**NO**'} |")
    return "\n".join(lines)


def report(out_dir: Path, model_path=None, *, jobs: int | None = None, progress=None) -> ReportSection:
    """Run everything for the shell pendulum, write figures, return the report section."""
    from . import figures

    start = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = default_jobs() if jobs is None else jobs
    planar = DEFAULT_MODEL if model_path is None else Path(model_path)
    contact = CONTACT_MODEL if model_path is None else None
    sims = load_sims(planar, contact)
    planar_sim = sims.get("mujoco_planar")
    # the timestep study needs the joint-coupled twin (its stiffness is scaled with the step)
    study = [Task("open_loop", "convergence", "convergence", path=str(planar_sim.path))] if planar_sim else []
    results = evaluate(list(SCENARIOS), planar, contact, jobs=jobs, progress=progress,
                       extra_tasks=study)
    points, orders = results.pop("convergence") if study else ([], {})
    conv_wall = sum(p.wall_s for p in points)
    records = [r for res in results.values() for r in res.records]
    rows, derivation_records = errata()
    records = derivation_records + records
    for integ, order in orders.items():
        records.append(judge(SYSTEM, "convergence", "analytic_C", f"mujoco_planar_{integ}",
                             "observed_order", order, None, conv_wall,
                             note="slope of log(error) vs log(dt); informational"))
    figs = [figures.figure_open_loop(results["open_loop"].trajectories, out_dir),
            figures.figure_closed_loop(results["closed_loop"].trajectories, out_dir)]
    if points:
        figs.append(figures.figure_convergence(points, orders, out_dir))
    params = results["open_loop"].params
    wall = time.perf_counter() - start
    md = _markdown(results, records, rows, points, orders, params, figs, planar, contact, wall, jobs)
    return ReportSection(SYSTEM, "Pendulum-driven ball robot (Ylikorpi et al.)", md, figs,
                         records, rows, wall)


def _convergence_md(points, orders, fig: str) -> list[str]:
    rk4 = {p.timestep: p for p in points if p.integrator == "RK4"}
    follows = all(p.position_error_m <= 2 * p.coupling_violation_m for p in rk4.values())
    return [
        "### Convergence in the MuJoCo timestep (planar twin, open loop)",
        "",
        "| integrator | dt [s] | ball position error [m] | coupling violation [m] |",
        "|---|---|---|---|",
    ] + [f"| {pt.integrator} | {pt.timestep:g} | {pt.position_error_m:.3e} | "
         f"{pt.coupling_violation_m:.3e} |" for pt in points] + [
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


def _markdown(results, records, rows, points, orders, params, figs, planar, contact, wall, jobs) -> str:
    ol = results["open_loop"]
    p = params
    settle = ol.trajectories.get("mujoco_contact")
    settle = settle.metadata.get("settle") if settle else None
    failed = [r for r in records if not r.passed]
    head = {r.candidate: r.value for r in records
            if r.scenario == "open_loop" and r.metric == "ball_position_max_abs_m"
            and r.reference == "analytic_C"}
    disagree = [r for r in rows if r.verdict == "erratum"]
    route = max((r.value for r in records if r.metric == "energy_max_rel_diff"), default=float("nan"))
    lines = [
        f"Source: `../shared/seeds/001_f42e332ae909afb8.txt`. MJCF: `{_rel(planar)}`"
        + (f", `{_rel(contact)}`" if contact else "") + ".",
        "",
        f"**Verdict:** {len(records) - len(failed)} of {len(records)} judged cases pass"
        + (" — **failures:** " + ", ".join(f"{r.scenario}/{r.candidate}/{r.metric}" for r in failed)
           if failed else "") + ".",
        "",
        "Open loop, max ball-position difference to analytic C: "
        + ", ".join(f"{k} {_fmt(v)} m" for k, v in head.items() if k.startswith("mujoco"))
        + f"; excess vs correct {_fmt(head['analytic_excess'])} m"
        + f" (paper's Matlab-vs-Adams figure: < 2e-8 m). The six formulations agree to "
        f"{_fmt(max(v for k, v in head.items() if k.startswith('analytic_') and k != 'analytic_excess' and 'ode45' not in k))} m.",
        "",
        "### Parameters (read from the MJCF)",
        "",
        "| M1 [kg] | M2 [kg] | R [m] | e [m] | J1 [kg m²] | J2 [kg m²] | c1 [N m s/rad] | c2 [N m s/rad] | g [m/s²] |",
        "|---|---|---|---|---|---|---|---|---|",
        "| " + " | ".join(f"{v:g}" for v in p.as_tuple()) + " |",
        "",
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
        "### Figures",
        "",
        f"![Fig. 2 reproduced]({figs[0]})",
        "",
        f"![Fig. 3 reproduced]({figs[1]})",
        "",
    ]
    if points:
        lines += _convergence_md(points, orders, figs[2])
    lines += [
        "### Errata: Appendix 1 against the derivation",
        "",
        f"All six formulations were derived by two routes (energies as printed, and energies "
        f"written once in the observables and mapped); the routes agree to {route:.1e} "
        "(relative, at seeded random states). "
        f"{sum(r.verdict == 'agrees' for r in rows)} printed non-zero entries agree with the "
        f"derivation, {len(disagree)} disagree. The OCR repairs needed to read the print:",
        "",
        "| where | printed (OCR) | read as | verdict |",
        "|---|---|---|---|",
    ]
    lines += [f"| {r.source} | {r.printed} | {r.derived} | {r.verdict} |" for r in rows
              if r.verdict != "agrees"]
    lines += [
        "",
        "### Cases",
        "",
        _case_table(records),
        "",
        "### Run times",
        "",
        f"Whole shell-pendulum section: {wall:.1f} s with {jobs} process(es). Per simulation "
        "(s): " + ", ".join(f"{res.scenario}/{k} {t.wall_s:.2f}" for res in results.values()
                            for k, t in res.trajectories.items()
                            if k in ("analytic_C", "analytic_C_ode45", "mujoco_planar",
                                     "mujoco_contact")) + ".",
    ]
    return "\n".join(lines)
