"""Report section, figures and animation of a :class:`crossval.api.ModelSystem`, drawn generically."""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from .core.contract import AnimationSpec, Headline, SectionText
from .core.mjcf import load_model
from .core.resources import display_path


def _diff(ref, cand, obs) -> np.ndarray:
    d = np.asarray(cand[obs], float) - np.asarray(ref[obs], float)
    return np.linalg.norm(d.reshape(len(d), -1), axis=1)


def figures(system, result, out_dir: Path) -> list[str]:
    """Per scenario: each compared observable's difference to the analytic model, log scale, one
    panel per unit (a panel never mixes units)."""
    from .core.figures import floor, legend_below, max_envelope, new_figure, save   # matplotlib: only when drawn
    names = []
    by_unit: dict[str, list[str]] = {}
    for obs in system.tolerances:
        by_unit.setdefault(system.units.get(obs, ""), []).append(obs)
    for sc, res in result.scenarios.items():
        ref = res.runs["analytic"]
        fig, axs = new_figure(len(by_unit), 1, size=(8, 0.6 + 3.6 * len(by_unit)), bottom=1.0, hgap=1.2)
        axs = [axs] if len(by_unit) == 1 else list(axs)
        for ax, (unit, observables) in zip(axs, by_unit.items()):
            for label, traj in res.runs.items():
                if label == "analytic":
                    continue
                for obs in observables:
                    tol = system.tolerances[obs]
                    t, y, note = max_envelope(ref.time, floor(_diff(ref, traj, obs)))
                    line, = ax.semilogy(t, y, label=f"{label}: {obs}{note}")
                    if tol.limit is not None:
                        ax.axhline(tol.limit, color=line.get_color(), ls="--", lw=1,
                                   label=f"tolerance {tol.limit:g} {unit}".rstrip())
            ax.set_xlabel("time [s]")
            ax.set_ylabel(f"|MuJoCo - analytic| [{unit or '1'}]")
            ax.grid(True, which="both", alpha=0.3)
            legend_below(ax, ncol=2)
        axs[0].set_title(f"{system.name} / {sc}: difference to the analytic model")
        names.append(save(fig, out_dir, f"{system.name}_{sc}.png"))
    return names


def section(system, result) -> SectionText:
    """Parameters (read from the MJCF), scenarios, the agreement and the closed-form checks."""
    lines = [f"Source: {system.citation} MJCF: `{display_path(system.mjcf)}`. "
             "A model brought through the public API (`crossval.api.ModelSystem`).", "",
             "### Parameters (read from the MJCF)", "",
             "| parameter | MJCF field | value |", "|---|---|---|"]
    lines += [f"| {n} | `{system.parameters[n]}` | {v:g} |"
              for n, v in zip(system.model.param_names, result.params)]
    lines += ["", "### Scenarios", ""]
    lines += [f"* **{sc.name}**: {sc.description} ({sc.t_final:g} s, hold {sc.hold_period:g} s)"
              for sc in (r.scenario for r in result.scenarios.values())]
    if "convergence" in result.studies:
        points, orders = result.studies["convergence"]
        lines += ["", "### Convergence in the MuJoCo timestep", "",
                  "| integrator | dt [s] | error | device |", "|---|---|---|---|"]
        lines += [f"| {p.integrator} | {p.timestep:g} | {p.error:.3e} | "
                  f"{p.device:.3e} |" if np.isfinite(p.device) else
                  f"| {p.integrator} | {p.timestep:g} | {p.error:.3e} | - |" for p in points]
        lines += ["", "Observed order: " + ", ".join(f"{k} {v:.2f}" for k, v in orders.items()) + "."]
    lines += _equations_beside_trajectories(result)
    if system.notes:
        lines += ["", system.notes]
    return SectionText("\n".join(lines), headlines(system, result))


def headlines(system, result) -> list[Headline]:
    """Per scenario: the compared observable closest to its tolerance, max |Δ| over the whole run."""
    heads = []
    for sc, res in result.scenarios.items():
        vals = [r for r in res.records if r.reference == "analytic" and not r.premise]
        if vals:
            worst = max(vals, key=lambda r: r.value / r.tolerance if r.tolerance else 0.0)
            obs = worst.metric.split("_max_abs")[0]
            unit = system.units.get(obs, "")
            anchor = "our aim" + (f": ≤ {worst.tolerance:g} {unit}".rstrip() if worst.tolerance is not None else "")
            twin = "MuJoCo" if worst.candidate == "mujoco" else f"MuJoCo ({worst.candidate})"
            heads.append(Headline.of(worst, f"{obs.replace('_', ' ')}, max |Δ| {twin} vs analytic", unit,
                                     anchor, "aim", res.scenario.t_final))
    return heads


def _equations_beside_trajectories(result) -> list[str]:
    """The equation-level check's figure beside each scenario's trajectory figure, with what
    their pairing means (both computed in this run)."""
    eq = result.equations
    if eq is None:
        return []
    dyn = [r for r in eq.records if r.kind == "dynamics"]
    cons = [r for r in eq.records if r.equation == "constraints"]
    rows = []
    for sc, res in result.scenarios.items():
        for r in res.records:
            if r.reference == "analytic" and not r.premise and r.tolerance is not None:
                rows.append(f"| {sc}: {r.metric} | {r.value:.3g} | {r.tolerance:g} |")
    worst = max(dyn, key=lambda r: r.relative)
    agree = all(r.passed for r in eq.records)
    lines = ["", "### Equations and trajectories, side by side", "",
             "| quantity | value | tolerance |", "|---|---|---|",
             f"| largest relative residual of an equation ({worst.equation}, {eq.states} "
             f"states) | {worst.relative:.2g} | {worst.tolerance:.2g} |",
             f"| largest constraint velocity at the model's velocities [m/s] | "
             f"{max(r.residual_max for r in cons):.2g} | {min(r.tolerance for r in cons):.2g} |",
             *rows, ""]
    if agree:
        lines.append("The model's equations are MuJoCo's, state by state, to the check's "
                     "resolution: the trajectory difference above does not come from the "
                     "model's equations but from how the two sides integrate them (MuJoCo's "
                     "soft contacts and constraint solver, its timestep; the analytic "
                     "integrator's tolerance).")
    else:
        lines.append("The model's equations differ from MuJoCo's (the equation table names the "
                     "terms): the trajectory difference starts there.")
    return lines


def animation(system, result, scenario: str) -> AnimationSpec | None:
    """The twin and the analytic state put into the same model by the user's ``to_mujoco``."""
    runs = result.scenarios[scenario].runs
    if "mujoco" not in runs or "qpos" not in runs["mujoco"].diagnostics:
        return None
    model = load_model(result.mjcfs[0])
    ref, tw = runs["analytic"], runs["mujoco"]
    step = max(1, int(round(1.0 / 30.0 / (ref.time[1] - ref.time[0]))))
    idx = np.arange(0, len(ref.time), step)
    data = mujoco.MjData(model)
    p = np.asarray(result.params, float)
    u = np.vstack([np.column_stack(list(ref.inputs.values())), np.zeros((1, len(ref.inputs)))])
    ghost = []
    for i in idx:
        mujoco.mj_resetData(model, data)
        system.to_mujoco(model, data, ref.time[i], ref["state"][i], u[i], p)
        ghost.append(data.qpos.copy())
    obs = next(iter(system.tolerances))
    options = {"ghost_rgba": (1.0, 0.15, 1.0, 0.0)}      # magenta: rare in a twin's own colours
    if system.ghost_bodies:
        options["ghost_bodies"] = tuple(system.ghost_bodies)
    if system.animation_body:
        from .core.animate_draw import track_body
        options["camera"] = track_body(model, system.animation_body, distance=1.5, azimuth=90,
                                       elevation=-35)
    return AnimationSpec(model, ref.time[idx], tw["qpos"][idx], np.array(ghost),
                         _diff(ref, tw, obs)[idx],
                         f"|{obs} MuJoCo - analytic| [{system.units.get(obs, '')}]",
                         options)
