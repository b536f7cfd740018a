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
from analytic.shell_pendulum.numeric import numeric_model
from analytic.shell_pendulum.params import ShellPendulumParams
from analytic.shell_pendulum.simulate import ODE45, TIGHT, simulate
from crossval.mjcf import load_model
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


def _params_agree(a: ShellPendulumParams, b: ShellPendulumParams) -> list[str]:
    return [k for k, v in vars(a).items() if not np.isclose(v, getattr(b, k), rtol=1e-12, atol=0)]


def evaluate(scenario: str, planar: str | Path | None, contact: str | Path | None, *,
             all_excess: bool | None = None, progress=None) -> ScenarioResult:
    """Run ``scenario`` on the given MJCF files (either may be None) and judge every pair.

    The analytic parameters come from the first file given; when both are
    given they must describe the same robot (else a ModelError-like ValueError
    names the differing fields).
    """
    sc = SCENARIOS[scenario]
    closed = scenario == "closed_loop"
    start = time.perf_counter()
    sims: dict[str, ShellPendulumSim] = {}
    for label, path in (("mujoco_planar", planar), ("mujoco_contact", contact)):
        if path is not None:
            sim = ShellPendulumSim(load_model(path), path)
            kind = f"mujoco_{sim.layout.kind}"
            sims[kind] = sim
    if not sims:
        raise ValueError("evaluate() needs at least one MJCF file")
    first = next(iter(sims.values()))
    params = first.params
    for sim in sims.values():
        diff = _params_agree(params, sim.params)
        if diff:
            raise ValueError(f"{first.path} and {sim.path} describe different robots: {diff}")
    R = params.shell_radius
    res = ScenarioResult(scenario, params)
    tick = progress or (lambda label: None)

    def run_analytic(name, excess=False, settings=TIGHT, label=None):
        tick(label or name)
        traj = simulate(numeric_model(name, params, excess), sc.law(), sc.t_final, settings)
        traj.label = label or traj.label
        res.trajectories[traj.label] = traj
        return traj

    ref = run_analytic("C", label=REFERENCE)
    for name in FORMULATIONS:
        if name != "C":
            res.records += compare(scenario, ref, run_analytic(name), "formulation", R)
    res.records += compare(scenario, ref, run_analytic("C", settings=ODE45, label="analytic_C_ode45"),
                           "integrator", R)
    excess_ref = run_analytic("C", excess=True, label="analytic_excess")
    res.records += compare(scenario, ref, excess_ref, None, R, excess_bound=True)
    if all_excess if all_excess is not None else not closed:
        for name in FORMULATIONS:
            if name != "C":
                res.records += compare(scenario, excess_ref,
                                       run_analytic(name, excess=True, label=f"analytic_{name}_excess"),
                                       "formulation", R)

    for kind, sim in sims.items():
        tick(kind)
        traj = sim.simulate(sc.law(), sc.t_final, label=kind)
        res.trajectories[kind] = traj
        res.records += compare(scenario, ref, traj, "mujoco", R)
        res.records += device_records(scenario, traj, R)
    if "mujoco_planar" in sims or "mujoco_contact" in sims:
        sim = sims.get("mujoco_planar") or sims["mujoco_contact"]
        tick("mujoco_excess")
        label = "mujoco_excess" if sim.layout.kind == "planar" else "mujoco_contact_excess"
        traj = sim.simulate(sc.law(), sc.t_final, excess=True, label=label)
        res.trajectories[label] = traj
        res.records += compare(scenario, excess_ref, traj, "mujoco", R)
        res.records += compare(scenario, res.trajectories[f"mujoco_{sim.layout.kind}"], traj, None,
                               R, excess_bound=True)
    res.wall_s = time.perf_counter() - start
    return res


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
