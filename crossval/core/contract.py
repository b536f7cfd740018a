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


ANCHOR_KINDS = ("paper", "aim")


@dataclass(frozen=True)
class Headline:
    """One row of the report's landing table: a scenario's figure against its anchor.

    A headline is the figure over the *whole* scenario on the raw signal: a windowed or
    filtered figure may be a case (labelled with its window and filter), never a headline
    (:func:`crossval.core.render.check` refuses one whose ``window_s`` is not the whole run or
    whose ``filter`` is set).  Build one from its case with :meth:`of`.

    Parameters
    ----------
    system, scenario : str
    quantity : str
        What the figure is, in words (no code names).
    value : float
        The figure, in ``unit``.
    unit : str
        Its unit (``"m"``, ``"rad/s"``, ``"1"`` for a ratio).
    anchor : str
        The anchor in words, e.g. ``"the paper's Matlab-vs-Adams figure"``.
    tolerance : float or None
        The anchor's number, in ``unit`` (None: no number to hold the figure against).
    anchor_kind : {"paper", "aim"}
        ``"paper"``: a figure printed in the source; ``"aim"``: one we set, with ``reason``.
    reason : str
        Why this anchor.
    window_s : (float, float) or None
        The time span the figure covers [s] (None: not stated).
    duration_s : float or None
        The scenario's duration [s].
    filter : str or None
        A filter applied to the signal (None: the raw signal).
    bound : {"max", "min"}
        ``"max"``: the figure meets its anchor at or below it; ``"min"``: at or above.
    """

    system: str
    scenario: str
    quantity: str
    value: float
    unit: str
    anchor: str
    tolerance: float | None = None
    anchor_kind: str = "aim"
    reason: str = ""
    window_s: tuple[float, float] | None = None
    duration_s: float | None = None
    filter: str | None = None
    bound: str = "max"

    def __post_init__(self):
        if self.anchor_kind not in ANCHOR_KINDS:
            raise ValueError(f"headline {self.system}/{self.scenario}: anchor_kind must be one of "
                             f"{ANCHOR_KINDS}, not {self.anchor_kind!r}")
        if self.bound not in ("max", "min"):
            raise ValueError(f"headline {self.system}/{self.scenario}: bound must be 'max' or 'min'")

    @classmethod
    def of(cls, record: CaseRecord, quantity: str, unit: str, anchor: str, anchor_kind: str,
           duration_s: float, tolerance: Tolerance | None = None, reason: str | None = None) -> "Headline":
        """The headline of a whole-run, raw ``record`` (its tolerance, or ``tolerance`` when given:
        an anchor held against an informational figure)."""
        tol = tolerance if tolerance is not None else (
            None if record.tolerance is None else Tolerance(record.tolerance, record.note, record.bound))
        return cls(record.system, record.scenario, quantity, float(record.value), unit, anchor,
                   None if tol is None or tol.limit is None else float(tol.limit), anchor_kind,
                   reason if reason is not None else (tol.reason if tol is not None else ""),
                   (0.0, float(duration_s)), float(duration_s), None, tol.bound if tol else "max")

    @property
    def margin(self) -> float | None:
        """value / tolerance (None without a tolerance); at most 1 meets a ``"max"`` anchor."""
        if self.tolerance is None or not self.tolerance:
            return None
        return float(self.value) / float(self.tolerance)

    @property
    def met(self) -> bool | None:
        """Whether the figure meets its anchor (None without a number); NaN never does."""
        if self.tolerance is None:
            return None
        return Tolerance(self.tolerance, self.reason or "anchor", self.bound).admits(self.value)

    @property
    def whole_run(self) -> bool:
        """The figure covers the whole scenario (or says nothing of its window) on the raw signal."""
        if self.filter is not None:
            return False
        if self.window_s is None or self.duration_s is None:
            return self.window_s is None
        t0, t1 = self.window_s
        return abs(t0) <= 1e-9 and abs(t1 - self.duration_s) <= 1e-9 * max(1.0, self.duration_s)

    def to_json(self) -> dict:
        """The ``summary.json`` entry (see :func:`crossval.report.summary`)."""
        margin = self.margin
        return {"system": self.system, "scenario": self.scenario, "quantity": self.quantity,
                "value": float(self.value), "unit": self.unit, "tolerance": self.tolerance,
                "margin": margin if margin is None or math.isfinite(margin) else None,
                "bound": self.bound, "met": self.met, "anchor": self.anchor,
                "anchor_kind": self.anchor_kind, "reason": self.reason,
                "window_s": None if self.window_s is None else [float(v) for v in self.window_s],
                "duration_s": self.duration_s, "filter": self.filter}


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

    # -- the equation-level check ---------------------------------------------------------
    def equations(self, params: Any, mjcfs: Sequence[Path], references: Mapping[str, Trajectory]):
        """The analytic models' equations and their state maps into the twins, for the
        equation-level check (:class:`crossval.core.equations.EquationSpec`; None: none).
        ``references``: each scenario's reference run, where there is one (possibly empty)."""
        return None

    def animation(self, result: Any, scenario: str) -> AnimationSpec | None:
        """The twin and its analytic ghost for one finished scenario (None: not animated)."""
        return None

    #: the scenario shown by ``crossval report --animations``
    animated_scenario: str | None = None
    #: the side whose trajectories give the equation-level check its states along each
    #: scenario (:meth:`equations`); in a report the check reuses those runs
    equations_reference: str | None = None
    #: whether :meth:`equations` reads its ``references`` (a box drawn from them); a system
    #: whose models do not sets False, and ``crossval equations`` then runs the reference runs
    #: on the pool beside the random states' evaluation instead of before it
    equations_use_references: bool = True
