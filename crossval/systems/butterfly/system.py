"""The butterfly robot on the System contract: thin, delegating to the modules of this package.

Sides of a scenario (labels as in ``summary.json``): ``model1`` (reduced Lagrangian), ``model2``
(excess coordinates with multipliers; not in quick mode), ``mujoco`` (the twin),
``model1:outline-rule`` (model 1 with the outline-arc-length rolling term; ``pulse``, not in quick
mode) and ``sliding`` (the sliding phase after the traction limit; needs model 1 and model 2).
"""
from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Sequence

from analytic.butterfly import simulate
from crossval.core.contract import Checks, SectionText, Side, System
from crossval.core.errors import UsageError

# checks, figures, section and animation are imported by the methods that use them: a
# sweep's run needs none of them (nor matplotlib behind the figures)
from . import comparisons as _comparisons
from . import model as _model
from . import runs
from . import scenarios as _scenarios
from .twin import Twin, run_twin

CITATION = ('Z. A. O. Murad, "Alternate representation of butterfly robot", MSc thesis, Norwegian '
            "University of Science and Technology (NTNU), Department of Engineering Cybernetics, 2018")


class ButterflySystem(System):
    """Ball rolling on two 8-shaped plates turned by a motor: models 1 and 2 against the MuJoCo twin."""

    name = "butterfly"
    title = "Butterfly robot"
    citation = CITATION
    models = ("butterfly.xml",)
    required_names = _model.REQUIRED
    sweep_aliases = {}
    actuator_channels = {"frame_motor": "motor_torque"}

    def load(self, mjcf):
        return _model.load(mjcf)

    def combine(self, loaded):
        if len(loaded) != 1:
            raise UsageError(f"the butterfly runs one MJCF at a time, got {len(loaded)}: "
                             + ", ".join(str(p) for p, _ in loaded))
        return loaded[0][1]

    def scenarios(self, params, quick: bool = False):
        return _scenarios.scenarios(params, quick)

    def sides(self, params, mjcfs: Sequence[Path], scenario, quick: bool = False) -> list[Side]:
        if scenario.initial:
            raise UsageError(f"butterfly scenario {scenario.name!r}: every side starts with the ball at rest in "
                             f"the upper dip and the frame level; an initial state {dict(scenario.initial)} "
                             "is not supported")
        out = [Side("model1", "analytic", partial(runs.run_model1, params, scenario), cost=1.0),
               Side("mujoco", "mujoco", partial(run_twin, str(mjcfs[0]), params, scenario),
                    cost=2.0 * scenario.t_final)]
        needs = ("model1",)
        if not quick:
            out.append(Side("model2", "analytic", partial(runs.run_model2, params, scenario), cost=1.5))
            needs = ("model1", "model2")
            if scenario.name == "pulse":
                out.append(Side("model1:outline-rule", "analytic",
                                partial(runs.run_model1, params, scenario, "outline"), cost=1.0))
        out.append(Side("sliding", "analytic", partial(runs.run_sliding, params, scenario), cost=0.2,
                        needs=needs))
        return out

    def prepare(self, params, sides) -> None:
        """Load the models once, before the sides are forked: the generated functions from the disk
        cache (derived and compiled only on a cold one) and the held-input kernels."""
        labels = {s.label for s in sides}
        variants = ("centre", "outline") if "model1:outline-rule" in labels else ("centre",)
        simulate.prepare(params, variants, model2="model2" in labels)

    def comparisons(self, params, scenario, runs_):
        return _comparisons.comparisons(params, scenario, runs_)

    def premises(self, params, scenario, runs_):
        return _comparisons.premises(params, scenario, runs_)

    def simulate_twin(self, params, model, path, scenario):
        return Twin(model, params, path).run(scenario)

    def simulate_reference(self, params, scenario):
        return runs.run_model1(params, scenario)

    equations_reference = "model1"
    equations_use_references = False         # the box is fixed: see equations.py

    def equations(self, params, mjcfs, references):
        from .equations import spec
        return spec(params, [str(p) for p in mjcfs], references)

    def checks(self, params, mjcfs, quick: bool = False) -> Checks:
        from . import checks as _checks
        return _checks.checks(params, mjcfs, quick)

    def figure_parts(self, result):
        from . import figures as _figures
        return _figures.parts(result)

    def section(self, result) -> SectionText:
        from . import section as _section
        return _section.section(result)

    animated_scenario = "pulse"

    def animation(self, result, scenario):
        from .animation import animation
        return animation(result, scenario)


SYSTEM = ButterflySystem()
