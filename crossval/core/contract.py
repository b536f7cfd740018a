"""The System contract: what every robot implements, so that the harness does the rest once.

A system is a mechanism with an analytic model (in ``analytic/<robot>/``,
pure physics) and one or more MuJoCo twins (MJCF files).  Its class, in
``crossval/systems/<robot>/``, answers a fixed set of questions; the harness
core (:func:`crossval.core.harness.run`) runs the answers, compares, judges,
and the report, sweeps, variants and CLI are built on its result.

Data flow of one scenario::

    MJCF --load--> params --scenarios--> Scenario --sides--> [Side...] --run--> {label: Trajectory}
         --comparisons / premises--> [Comparison...] --judge--> [CaseRecord...]

Every side returns the one result type, :class:`~crossval.core.trajectory.Trajectory`,
labelled with the name used in ``summary.json`` (``"analytic_C"``, ``"mujoco_planar"``).
"""
from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from .drawing import FigurePart, draw_parts
from .errors import ModelError
from .records import CaseRecord, Erratum, Tolerance
from .signals import InputLaw
from .trajectory import Trajectory

Runs = Mapping[str, Trajectory]


@dataclass(frozen=True)
class Scenario:
    """A test input and its duration.

    Parameters
    ----------
    name : str
    t_final : float
        Simulated time [s].
    hold_period : float
        Zero-order-hold period [s]; an integer number of MuJoCo steps.
    law : callable
        ``law() -> InputLaw``: a fresh law (laws keep state, e.g. a PI integral).
    description : str
    initial : mapping
        Named initial state, in the system's coordinates (empty: the system's rest state).
    """

    name: str
    t_final: float
    hold_period: float
    law: Callable[[], InputLaw]
    description: str = ""
    initial: Mapping[str, float] = field(default_factory=dict)

    @property
    def periods(self) -> int:
        return int(round(self.t_final / self.hold_period))


@dataclass(frozen=True)
class Side:
    """One simulation of a scenario: ``run(**needed) -> Trajectory``.

    ``run`` must be picklable (a :func:`functools.partial` of a module-level
    function) so that sides run on several processes with results identical to
    a serial run.  ``needs`` names sides whose trajectories ``run`` takes as
    keyword arguments (they run first).  ``cost`` is a rough run time [s] used
    only to start the longest simulations first.
    """

    label: str
    kind: str                      # "analytic", "mujoco" or "study"
    run: Callable[..., Any]
    cost: float = 1.0
    needs: tuple[str, ...] = ()


@dataclass(frozen=True)
class Comparison:
    """A metric of a candidate side against a reference side, and its tolerance.

    ``measure(runs) -> float``.  A premise comparison judges an assumption of
    the analytic model (``reference`` is then a premise name such as
    ``"scenario_premise"``); when it fails the run is outside the model.
    """

    reference: str
    candidate: str
    metric: str
    measure: Callable[[Runs], float]
    tolerance: Tolerance
    premise: bool = False
    #: wall time reported with the record (default: the candidate side's run time)
    wall_s: float | None = None
    #: where and when a failed premise was first left, e.g. ``"t = 3.21 s"`` (appended to the note)
    locate: Callable[[Runs], str] | None = None
    #: the magnitude of the quantity a ``"max"`` tolerance bounds (e.g. the reference's largest
    #: angle): a tolerance not below it would pass a candidate that did nothing, so the record
    #: fails and says so (for quantities that move; one that should stay 0 gives none)
    scale: Callable[[Runs], float] | None = None


@dataclass
class Checks:
    """Scenario-independent results: derivation, errata, geometry and device records."""

    records: list[CaseRecord] = field(default_factory=list)
    errata: list[Erratum] = field(default_factory=list)
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Headline:
    """One row of the report's landing table."""

    system: str
    scenario: str
    quantity: str
    value: float
    unit: str
    anchor: str


@dataclass
class SectionText:
    """What a system writes into its report section besides tables: prose and headlines."""

    prose: str
    headlines: list[Headline] = field(default_factory=list)


@dataclass
class AnimationSpec:
    """What :func:`crossval.core.animate.render_animation` needs to show a run.

    ``twin_qpos`` and ``ghost_qpos`` are qpos series of ``model`` at ``times``:
    the MuJoCo twin, and the analytic trajectory put into the same model (the
    ghost); ``options`` are the renderer's keywords (camera, hidden geoms...).
    """

    model: Any
    times: Any
    twin_qpos: Any
    ghost_qpos: Any
    difference: Any
    difference_label: str
    options: dict = field(default_factory=dict)


def params_mismatch(a: Any, b: Any, rtol: float = 1e-12) -> list[str]:
    """Fields of two parameter dataclasses that differ (numbers relatively by more than ``rtol``)."""
    out = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, (int, float)) and isinstance(y, (int, float)):
            if not math.isclose(x, y, rel_tol=rtol, abs_tol=0.0):
                out.append(f.name)
        elif x != y:
            out.append(f.name)
    return out


class System(ABC):
    """The contract every robot implements (see the module docstring for the data flow).

    Class attributes
    ----------------
    name : str
        Registry key and the ``system`` of every record.
    title : str
        The report section's heading.
    citation : str
        The source, cited bibliographically.
    models : tuple of str
        Bundled MJCF file names (in ``models_xml/``) run together by default.
    required_names : mapping
        ``{"body": (...), "actuator": (...)}``: how an MJCF file is recognised as this system's.
    sweep_aliases : mapping
        Derived sweep parameters: ``{"shell.radius": fn(spec, value)}``.
    actuator_channels : mapping
        ``{"pendulum_motor": "motor_torque"}``: which input channel each actuator carries.
    """

    name: str
    title: str
    citation: str
    models: tuple[str, ...]
    required_names: Mapping[str, tuple[str, ...]]
    sweep_aliases: Mapping[str, Callable[[Any, float], None]] = {}
    #: actuator name -> the analytic model's input channel it drives (a user's input file
    #: may name its columns either way; values are the channel's physical unit)
    actuator_channels: Mapping[str, str] = {}

    # -- models -------------------------------------------------------------------------
    def model_paths(self) -> list[Path]:
        """The bundled MJCF files of this system."""
        from .resources import model_path
        return [model_path(n) for n in self.models]

    @abstractmethod
    def load(self, mjcf: Path) -> Any:
        """Read and validate one MJCF file into the analytic model's parameters.

        Raises :class:`~crossval.core.errors.ModelError` for an unusable file and
        :class:`~crossval.core.errors.OutsideAnalyticModel` for a valid file the
        analytic model cannot represent.
        """

    def combine(self, loaded: Sequence[tuple[Path, Any]]) -> Any:
        """One parameter set for files run together: they must describe the same robot."""
        (first_path, first), *rest = loaded
        for path, params in rest:
            diff = params_mismatch(first, params)
            if diff:
                raise ModelError(path, f"describes a different robot than {first_path}: {diff}")
        return first

    # -- scenarios and sides -----------------------------------------------------------
    @abstractmethod
    def scenarios(self, params: Any, quick: bool = False) -> dict[str, Scenario]:
        """The scenarios, by name (``quick``: the variant and sweep workflows)."""

    @abstractmethod
    def sides(self, params: Any, mjcfs: Sequence[Path], scenario: Scenario,
              quick: bool = False) -> list[Side]:
        """Every simulation the scenario needs, on the given MJCF files."""

    @abstractmethod
    def comparisons(self, params: Any, scenario: Scenario, runs: Runs) -> list[Comparison]:
        """The judged pairs of the scenario's finished runs."""

    def premises(self, params: Any, scenario: Scenario, runs: Runs) -> list[Comparison]:
        """The analytic model's assumptions, judged on the runs (slip, lift-off, cone...)."""
        return []

    def prepare(self, params: Any, sides: Sequence[Side]) -> None:
        """Work to do once in the parent before sides run (derive, generate code, compile)."""

    # -- used by the harness's generic studies (timestep convergence) ----------------------
    def simulate_twin(self, params: Any, model: Any, path: Path, scenario: Scenario) -> Trajectory:
        """Run the MuJoCo twin compiled as ``model`` (a variant of ``path``) on a scenario."""
        raise NotImplementedError(f"{self.name} has no generic twin run")

    def simulate_reference(self, params: Any, scenario: Scenario) -> Trajectory:
        """Run the analytic reference on a scenario."""
        raise NotImplementedError(f"{self.name} has no generic reference run")

    # -- scenario-independent work and presentation ---------------------------------------
    def checks(self, params: Any, mjcfs: Sequence[Path], quick: bool = False) -> Checks:
        """Derivation, errata, geometry and device records (not tied to a scenario)."""
        return Checks()

    def studies(self, params: Any, mjcfs: Sequence[Path]) -> list[Side]:
        """Long studies for the report (e.g. convergence in the timestep), as sides."""
        return []

    def study_records(self, params: Any, results: Mapping[str, Any]) -> list[CaseRecord]:
        """Records of the finished studies."""
        return []

    def figures(self, result: Any, out_dir: Path) -> list[str]:
        """Write the section's figures into ``out_dir``; return their file names.

        Default: the :meth:`figure_parts`, one after the other.  Override either.
        """
        return draw_parts(self.figure_parts(result), out_dir)

    def figure_parts(self, result: Any) -> list[FigurePart]:
        """The section's figures as independent parts, which a report draws side by side
        (:func:`crossval.core.drawing.draw_parts`); empty: :meth:`figures` is one part."""
        return []

    def section(self, result: Any) -> SectionText:
        """The report section's prose (markdown) and landing-table headlines."""
        return SectionText("")

    def animation(self, result: Any, scenario: str) -> AnimationSpec | None:
        """The twin and its analytic ghost for one finished scenario (None: not animated)."""
        return None

    #: the scenario shown by ``crossval report --animations``
    animated_scenario: str | None = None
