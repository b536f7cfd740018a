"""The Sphericle as a :class:`~crossval.core.contract.System`: thin, delegating."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from analytic.sphericle.compiled import dynamic_rhs, kinematic_rhs
from analytic.sphericle.params import Params
from crossval.core.contract import (AnimationSpec, Checks, Comparison, Runs, Scenario, SectionText, Side,
                                    System)
from crossval.core.mjcf import load_model
from crossval.core.trajectory import Trajectory

# checks, figures and section are imported by the methods that use them (sympy, matplotlib)
from . import comparisons, model, premises, scenarios, twin
from .sides import ANALYTIC, CHART, KINEMATIC, PRINTED_N, build, dynamic_from

CITATION = ('C. Camicia, F. Conticelli and A. Bicchi, "Nonholonomic kinematics and dynamics of the '
            'Sphericle", Proc. IEEE/RSJ International Conference on Intelligent Robots and Systems '
            '(IROS), 2000')


class Sphericle(System):
    """A spherical shell rolling on the floor, driven by an inner differential-drive cart."""

    name = scenarios.NAME
    title = "The Sphericle (Camicia, Conticelli and Bicchi, IROS 2000)"
    citation = CITATION
    models = ("sphericle.xml",)
    required_names = model.REQUIRED_NAMES
    sweep_aliases: Mapping = {}

    def load(self, mjcf: Path) -> Params:
        """The parameters, after every MJCF check and the timestep check of every scenario."""
        compiled = load_model(mjcf)
        params = model.read_params(compiled, mjcf)
        for sc in scenarios.scenarios(params).values():
            model.check_timestep(compiled, mjcf, sc.hold_period)
        return params

    def scenarios(self, params: Params, quick: bool = False) -> dict[str, Scenario]:
        return scenarios.scenarios(params, quick)

    def sides(self, params: Params, mjcfs: Sequence[Path], scenario: Scenario,
              quick: bool = False) -> list[Side]:
        return build(params, mjcfs, scenario, quick)

    def prepare(self, params: Params, sides: Sequence[Side]) -> None:
        """Load the compiled right-hand sides once in the parent (from the disk cache; derived
        and compiled only on a cold one): forked workers inherit them."""
        labels = {s.label for s in sides}
        if labels & {ANALYTIC, PRINTED_N}:
            dynamic_rhs()
        if PRINTED_N in labels:
            dynamic_rhs(printed_n=True)
        if KINEMATIC in labels:
            kinematic_rhs("global")
        if CHART in labels:
            kinematic_rhs("chart")

    def comparisons(self, params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
        return comparisons.comparisons(params, scenario, runs)

    def premises(self, params: Params, scenario: Scenario, runs: Runs) -> list[Comparison]:
        return premises.premises(params, scenario, runs)

    def checks(self, params: Params, mjcfs: Sequence[Path], quick: bool = False) -> Checks:
        from . import checks
        return checks.checks(params, mjcfs, quick)

    def figure_parts(self, result: Any):
        from . import figures
        return figures.parts(result)

    def section(self, result: Any) -> SectionText:
        from . import section
        return section.section(result)

    # -- the harness's generic studies and the animation --------------------------------
    equations_reference = ANALYTIC
    equations_use_references = False         # the box is fixed: see equations.py

    def equations(self, params: Params, mjcfs: Sequence[Path], references):
        from .equations import spec
        return spec(params, [str(p) for p in mjcfs], references)

    def simulate_twin(self, params: Params, model: Any, path: Path, scenario: Scenario) -> Trajectory:
        """The twin compiled as ``model`` (a variant of ``path``) on ``scenario``: the start protocol,
        then the held law (:func:`.twin.simulate`)."""
        return twin.simulate(model, Path(path), params, scenario.law(), scenario.t_final, scenario.initial)

    def simulate_reference(self, params: Params, scenario: Scenario) -> Trajectory:
        """The analytic dynamic model on ``scenario`` from the start protocol's nominal state
        (:func:`.twin.nominal_state`; no MJCF is given here, so not from a settled twin)."""
        return dynamic_from(twin.nominal_state(scenario.initial), params, scenario)

    #: the run shown by ``crossval report --animations``: 3D rolling through large rotations
    animated_scenario = "turning"

    def animation(self, result: Any, scenario: str) -> AnimationSpec | None:
        from .animation import animation
        return animation(result, scenario)


SYSTEM = Sphericle()
