"""Running every side of a shell-pendulum scenario and judging the pairs.

Candidates of one scenario:

``analytic_A`` ... ``analytic_F``   the six formulations, TIGHT integrator
``analytic_C_ode45``                 formulation C with the paper's ode45 settings
``analytic_excess``                  formulation C with the excess reaction torque
``analytic_A_excess`` ...            the excess variant in the other five (open loop)
``mujoco_planar``                    shell_pendulum.xml (joint-coupled rolling)
``mujoco_contact``                   shell_pendulum_contact.xml (frictional contact)
``mujoco_excess``                    the planar MJCF with -tau applied to the shell again

The reference for every correct candidate is ``analytic_C`` (the paper's
Fig. 1 formulation), integrated with the tight setting.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from analytic.shell_pendulum.formulations import FORMULATIONS
from analytic.shell_pendulum.numeric import numeric_model, state_derivative_function
from analytic.shell_pendulum.params import ShellPendulumParams
from analytic.shell_pendulum.simulate import SETTINGS, simulate
from crossval.errors import ModelError
from crossval.mjcf import load_model
from crossval.parallel import run_tasks
from crossval.records import CaseRecord, judge
from crossval.trajectory import Trajectory

from .mujoco_side import ShellPendulumSim
from .scenarios import PAPER_POSITION_FIGURE, SCENARIOS, SYSTEM, compare

REFERENCE = "analytic_C"


@dataclass
class ScenarioResult:
    scenario: str
    params: ShellPendulumParams
    trajectories: dict[str, Trajectory] = field(default_factory=dict)
    records: list[CaseRecord] = field(default_factory=list)
    wall_s: float = 0.0
    metadata: dict = field(default_factory=dict)


def _params_agree(a: ShellPendulumParams, b: ShellPendulumParams) -> list[str]:
    return [k for k, v in vars(a).items() if not np.isclose(v, getattr(b, k), rtol=1e-12, atol=0)]


@dataclass(frozen=True)
class Task:
    """One simulation: ``side`` "analytic" (formulation, excess, settings name) or
    "mujoco" (MJCF path, excess)."""

    scenario: str
    side: str
    label: str
    formulation: str = "C"
    excess: bool = False
    settings: str = "tight"
    path: str = ""
    params: ShellPendulumParams | None = None


def cost(task: Task) -> float:
    """Rough run time [s] on this machine, to start the longest simulations first."""
    sc = SCENARIOS[task.scenario]
    if task.side == "analytic":
        return sc.t_final / sc.hold_period * (80e-6 if task.settings == "ode45" else 35e-6)
    if task.side == "convergence":
        return 1.0
    m = load_model(task.path)
    return sc.t_final / m.opt.timestep * (16e-6 if m.npair else 7e-6)


def run_task(task: Task):
    sc = SCENARIOS[task.scenario]
    if task.side == "convergence":
        from .convergence import convergence_study
        return convergence_study(task.path)
    if task.side == "analytic":
        traj = simulate(numeric_model(task.formulation, task.params, task.excess), sc.law(),
                        sc.t_final, SETTINGS[task.settings])
    else:
        sim = ShellPendulumSim(load_model(task.path), task.path)
        traj = sim.simulate(sc.law(), sc.t_final, excess=task.excess)
    traj.label = task.label
    return traj


def load_sims(planar: str | Path | None, contact: str | Path | None) -> dict[str, ShellPendulumSim]:
    """Validate the MJCF files; when both are given they must describe the same robot."""
    sims: dict[str, ShellPendulumSim] = {}
    for path in (planar, contact):
        if path is not None:
            sim = ShellPendulumSim(load_model(path), path)
            sims[f"mujoco_{sim.layout.kind}"] = sim
    if not sims:
        raise ValueError("no MJCF file given")
    first = next(iter(sims.values()))
    for sim in sims.values():
        diff = _params_agree(first.params, sim.params)
        if diff:
            raise ModelError(sim.path, f"describes a different robot than {first.path}: {diff}")
    return sims


def plan(scenario: str, sims: dict[str, ShellPendulumSim], all_excess: bool | None = None,
         quick: bool = False) -> list[Task]:
    """Every simulation a scenario needs (see the module docstring for the labels).

    ``quick`` keeps formulation C, its excess variant and the MuJoCo runs (the
    variant and sweep workflows: the six-way identity does not depend on the
    parameters and is checked by the tests).
    """
    params = next(iter(sims.values())).params
    closed = scenario == "closed_loop"
    A = lambda label, **kw: Task(scenario, "analytic", label, params=params, **kw)  # noqa: E731
    tasks = [A(REFERENCE)]
    if not quick:
        tasks += [A(f"analytic_{n}", formulation=n) for n in FORMULATIONS if n != "C"]
        if not closed:   # the paper's integrator check is its Fig. 2 B (open loop)
            tasks.append(A("analytic_C_ode45", settings="ode45"))
    tasks.append(A("analytic_excess", excess=True))
    if not quick and (all_excess if all_excess is not None else not closed):
        tasks += [A(f"analytic_{n}_excess", formulation=n, excess=True)
                  for n in FORMULATIONS if n != "C"]
    for kind, sim in sims.items():
        tasks.append(Task(scenario, "mujoco", kind, path=str(sim.path)))
    sim = sims.get("mujoco_planar") or sims["mujoco_contact"]
    label = "mujoco_excess" if sim.layout.kind == "planar" else "mujoco_contact_excess"
    tasks.append(Task(scenario, "mujoco", label, excess=True, path=str(sim.path)))
    return tasks


def judge_scenario(scenario: str, traj: dict[str, Trajectory], params: ShellPendulumParams) -> list[CaseRecord]:
    """All judged pairs of one scenario, from its trajectories."""
    R = params.shell_radius
    ref, ex = traj[REFERENCE], traj["analytic_excess"]
    records: list[CaseRecord] = []
    for label, t in traj.items():
        if label == REFERENCE or label == "analytic_excess":
            continue
        if label.startswith("analytic_") and label.endswith("_excess"):
            records += compare(scenario, ex, t, "formulation", R)
        elif label == "analytic_C_ode45":
            records += compare(scenario, ref, t, "integrator", R)
        elif label.startswith("analytic_"):
            records += compare(scenario, ref, t, "formulation", R)
        elif label.endswith("excess"):
            records += compare(scenario, ex, t, "mujoco", R)
            base = "mujoco_planar" if label == "mujoco_excess" else "mujoco_contact"
            records += compare(scenario, traj[base], t, None, R, excess_bound=True)
        else:
            records += compare(scenario, ref, t, "mujoco", R)
            records += device_records(scenario, t, R)
    records += compare(scenario, ref, ex, None, R, excess_bound=True)
    records.insert(0, validity_record(scenario, ref))
    return records


def validity_record(scenario: str, ref: Trajectory) -> CaseRecord:
    """The scenarios assume the pendulum stays below the horizontal.

    Past it (a variant whose pendulum is too weak for the pulse, or whose PI
    loop with the paper's gains does not stabilise), the pendulum turns over,
    the motion becomes sensitive to rounding, and a point-wise agreement figure
    no longer measures model correctness: two tight integrations of the *same*
    equations then differ by more than the tolerances.  Such a run fails here
    with that reason instead of producing misleading agreement numbers.
    """
    peak = float(np.max(np.abs(ref["pendulum_angle"])))
    return judge(SYSTEM, scenario, "scenario_premise", ref.label, "pendulum_angle_peak_rad", peak,
                 np.pi / 2, ref.wall_s,
                 note="pendulum must stay below horizontal for the agreement figures to be meaningful")


def evaluate(scenarios, planar: str | Path | None, contact: str | Path | None, *,
             jobs: int = 1, all_excess: bool | None = None, progress=None,
             extra_tasks=(), quick: bool = False) -> dict[str, ScenarioResult]:
    """Run the scenarios on the given MJCF files (either may be None) and judge every pair.

    The analytic parameters come from the MJCF files.  ``jobs`` > 1 spreads the
    simulations over processes (results are identical to a serial run).
    ``progress(label)`` is called as each simulation finishes.  ``extra_tasks``
    (e.g. the convergence study) share the process pool; their results are
    returned under their labels.
    """
    if isinstance(scenarios, str):
        scenarios = [scenarios]
    start = time.perf_counter()
    sims = load_sims(planar, contact)
    params = next(iter(sims.values())).params
    tasks = [t for sc in scenarios for t in plan(sc, sims, all_excess, quick)] + list(extra_tasks)
    if jobs > 1:   # derive and generate code once, before forking: the workers inherit it
        for name in {t.formulation for t in tasks if t.side == "analytic"}:
            state_derivative_function(name)
    order = sorted(range(len(tasks)), key=lambda i: -cost(tasks[i]))
    ran = run_tasks(run_task, [tasks[i] for i in order], jobs,
                    (lambda t: progress(f"{t.scenario}: {t.label}")) if progress else None)
    done = [None] * len(tasks)
    for i, r in zip(order, ran):
        done[i] = r
    results = {}
    for t, r in zip(tasks, done):
        if t.side == "convergence":
            results[t.label] = r
    for sc in scenarios:
        traj = {t.label: tr for t, tr in zip(tasks, done)
                if t.scenario == sc and t.side != "convergence"}
        res = ScenarioResult(sc, params, traj, judge_scenario(sc, traj, params))
        res.wall_s = sum(t.wall_s for t in traj.values())
        results[sc] = res
    for sc in scenarios:
        results[sc].metadata = {"elapsed_s": time.perf_counter() - start, "jobs": jobs}
    return results


def device_records(scenario: str, traj: Trajectory, radius: float) -> list[CaseRecord]:
    """Constraint violation of the modelling device (planar) or slip/penetration (contact).

    The device alone must not use up the agreement budget (the paper's figure):

    * planar: the joint coupling x = -R theta is a position error in itself,
      so its violation must stay below the figure;
    * contact: so must the slip x - (x0 - R theta_b); a penetration p
      shortens the rolling radius by p/2 and over a travel L moves the ball by
      L p / (2 R), so p must stay below 2 R figure / L;
    * the 3D shell's drift out of its plane and the x drift while settling
      get the same position figure.
    """
    meta = traj.metadata
    wall = traj.wall_s
    budget = PAPER_POSITION_FIGURE
    viol = float(np.max(np.abs(meta["coupling_violation"])))
    if meta["kind"] == "planar":
        return [judge(SYSTEM, scenario, "rolling_constraint", traj.label,
                      "coupling_violation_max_m", viol, budget, wall,
                      note="joint equality x = -R theta, against the paper's figure")]
    travel = float(np.max(np.abs(traj["ball_position"] - traj["ball_position"][0])))
    pen = float(np.max(np.abs(meta["penetration"])))
    lateral = float(np.max(np.abs(meta["lateral"])))
    out = [judge(SYSTEM, scenario, "rolling_constraint", traj.label, "slip_max_m", viol, budget,
                 wall, note="x - (x0 - R theta_b), against the paper's figure"),
           judge(SYSTEM, scenario, "rolling_constraint", traj.label, "penetration_max_m", pen,
                 2 * radius * budget / max(travel, radius), wall,
                 note=f"radius shortening p/2 over {travel:.3g} m of travel kept below the "
                      "paper's figure"),
           judge(SYSTEM, scenario, "planar_motion", traj.label, "lateral_drift_max_m", lateral,
                 budget, wall, note="the 3D shell must stay in its plane")]
    settle = meta.get("settle")
    if settle:
        out.append(judge(SYSTEM, scenario, "settling", traj.label, "settle_x_drift_m",
                         abs(settle["x_drift_m"]), budget, 0.0,
                         note=f"{settle['duration_s']} s at zero input before t = 0"))
    return out
