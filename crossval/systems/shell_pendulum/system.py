"""The pendulum-driven ball robot as a :class:`~crossval.core.contract.System`."""
from __future__ import annotations

from functools import partial
from pathlib import Path

import mujoco
import numpy as np

from crossval.core.contract import Checks, Side, System
from crossval.core.mjcf import load_model
from crossval.core.records import judge
from crossval.core.signals import steps_per_period
from crossval.core.studies import convergence_study

# figures, animation, section, checks and convergence are imported by the methods that use
# them: a sweep's run needs none of them (nor matplotlib and sympy behind them)
from . import comparisons
from .model import REQUIRED, ROLLING_COUPLING, read_params
from .scenarios import SCENARIOS, SYSTEM
from .sides import REFERENCE, kind_of, plan, run_analytic
from .twin import ShellPendulumSim

CITATION = ("T. Ylikorpi, A. J. Halme and P. J. Forsman, \"Unified representation of decoupled "
            "dynamic models for pendulum-driven ball-shaped robots\", Proceedings of the 28th "
            "European Conference on Modelling and Simulation (ECMS), 2014.")


def set_shell_radius(spec, radius: float) -> None:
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


def _convergence(system: "ShellPendulum", path: str):
    from . import convergence
    params, _ = read_params(load_model(path), path)
    return convergence_study(system, params, path, convergence.SPEC)


class ShellPendulum(System):
    """Ylikorpi et al.'s six unified formulations A–F against two MuJoCo twins.

    ``shell_pendulum.xml`` realizes rolling as a joint equality x = -R theta;
    ``shell_pendulum_contact.xml`` as a sphere on a floor through frictional
    contact.  Parameters: :class:`analytic.shell_pendulum.params.ShellPendulumParams`.
    """

    name = SYSTEM
    title = "Pendulum-driven ball robot (Ylikorpi et al.)"
    citation = CITATION
    models = ("shell_pendulum.xml", "shell_pendulum_contact.xml")
    required_names = REQUIRED
    sweep_aliases = {"shell.radius": set_shell_radius}
    actuator_channels = {"pendulum_motor": "motor_torque"}

    def load(self, mjcf: Path):
        model = load_model(mjcf)
        params, _ = read_params(model, mjcf)
        for sc in SCENARIOS.values():
            steps_per_period(sc.hold_period, model.opt.timestep, mjcf)
        return params

    def scenarios(self, params, quick: bool = False):
        return dict(SCENARIOS)

    def sides(self, params, mjcfs, scenario, quick: bool = False):
        return plan(params, mjcfs, scenario, quick)

    def prepare(self, params, sides) -> None:
        # load (or generate and compile, once per derivation) the compiled right-hand sides
        # and kernels before forking: the workers inherit them
        from analytic.shell_pendulum.compiled import compiled_rhs
        for f in {s.run.keywords.get("formulation", "C") for s in sides if s.kind == "analytic"}:
            compiled_rhs(f)

    def premises(self, params, scenario, runs):
        return [comparisons.premise(REFERENCE)]

    def comparisons(self, params, scenario, runs):
        return comparisons.comparisons(params.shell_radius, scenario.name == "closed_loop", runs)

    def checks(self, params, mjcfs, quick: bool = False):
        # the derivation against the print does not depend on the parameters: not per variant
        if quick:
            return Checks()
        from .checks import cached_derivation_checks
        return cached_derivation_checks()

    def studies(self, params, mjcfs):
        planar = [str(p) for p in mjcfs if kind_of(p) == "planar"]
        return [Side("convergence", "study", partial(_convergence, self, planar[0]), 1.0)] if planar else []

    def study_records(self, params, results):
        if "convergence" not in results:
            return []
        points, orders = results["convergence"]
        wall = sum(p.wall_s for p in points)
        return [judge(SYSTEM, "convergence", REFERENCE, f"mujoco_planar_{integ}", "observed_order",
                      order, None, wall, note="slope of log(error) vs log(dt); informational")
                for integ, order in orders.items()]

    def simulate_twin(self, params, model, path, scenario):
        return ShellPendulumSim(model, path).simulate(scenario.law(), scenario.t_final)

    def simulate_reference(self, params, scenario):
        return run_analytic(params, scenario)

    def figure_parts(self, result):
        from . import figures
        return figures.parts(result)

    def section(self, result):
        from . import section
        return section.section(result)

    equations_reference = REFERENCE
    equations_use_references = False         # the box is fixed: see equations.py

    def equations(self, params, mjcfs, references):
        from .equations import spec
        return spec(params, [str(p) for p in mjcfs])

    animated_scenario = "open_loop"

    def animation(self, result, scenario):
        from . import animation
        return animation.animation(result, scenario)
