"""Parameter sweeps: variants of a base MJCF built with MjSpec, each cross-validated.

``crossval sweep SYSTEM --set ELEMENT.FIELD=START:STOP:N [--set ...]`` builds the
Cartesian grid of the given ranges (one or two axes).  Each variant is made from
the base file with :class:`mujoco.MjSpec` (no text editing of XML), written out
as its own MJCF (so that it can be opened in the viewer or re-run with
``crossval run``), and cross-validated with
``harness.run(system, [path], [scenario], quick=True)``.

``ELEMENT`` is the name of a body, joint, geom or actuator; ``FIELD`` an
attribute of that MjSpec element (``mass``, ``ipos[2]``, ``inertia[1]``,
``damping``, ``size[0]``, ``gear[0]``...).  Vector fields take an index;
scalar fields stored as arrays use component 0.  A system may also define
named derived parameters (``System.sweep_aliases``), for example ``shell.radius``,
which moves every place the radius appears together.

Before anything runs: the requests are parsed, duplicated parameters and more
than two axes refused, the grid size bounded (:data:`MAX_VARIANTS` unless
``--max-variants`` says more), and each axis's end values applied alone to the
base and validated, so that a bad field or a non-physical range is one clear
error.  Then the variants are built lazily, in the workers, one at a time: a
variant that fails (an unphysical combination, a model outside the analytic
model, an unstable run) becomes a row that says why, and the others complete.
The output folder is written as a whole (:class:`~crossval.core.outputs.OutputFolder`).
"""
from __future__ import annotations

import csv
import itertools
import json
import os
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .core.errors import CrossvalError, ModelError, OutsideAnalyticModel, UsageError
from .core.mjcf import spec_to_xml

#: the largest grid run without ``--max-variants``
MAX_VARIANTS = 10_000

_SET = re.compile(r"^(?P<el>[A-Za-z_][\w\-]*)\.(?P<field>[A-Za-z_]\w*)(\[(?P<idx>\d+)\])?="
                  r"(?P<start>[^:]+):(?P<stop>[^:]+):(?P<n>[^:]+)$")


class SweepError(UsageError):
    """A sweep request that cannot be carried out (bad --set, empty range, unreachable scheduler)."""


@dataclass(frozen=True)
class Axis:
    element: str
    field: str
    index: int | None
    values: tuple[float, ...]

    @property
    def name(self) -> str:
        return f"{self.element}.{self.field}" + ("" if self.index is None else f"[{self.index}]")


def parse_set(text: str) -> Axis:
    """``"pendulum.mass=1:3:5"`` -> Axis with 5 values from 1 to 3 (inclusive)."""
    m = _SET.match(text.strip())
    if not m:
        raise SweepError(f"--set {text!r}: expected ELEMENT.FIELD=START:STOP:N, e.g. pendulum.mass=1:3:5")
    try:
        start, stop = float(m["start"]), float(m["stop"])
    except ValueError:
        raise SweepError(f"--set {text!r}: START and STOP must be numbers") from None
    try:
        n = int(m["n"])
    except ValueError:
        raise SweepError(f"--set {text!r}: N must be a whole number, not {m['n']!r}") from None
    if n < 1:
        raise SweepError(f"--set {text!r}: empty range (N = {n})")
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise SweepError(f"--set {text!r}: START and STOP must be finite")
    idx = None if m["idx"] is None else int(m["idx"])
    return Axis(m["el"], m["field"], idx, tuple(float(v) for v in np.linspace(start, stop, n)))


def check_axes(axes: list[Axis], max_variants: int = MAX_VARIANTS) -> int:
    """Refuse duplicated parameters, more than two axes and oversized grids; return the size."""
    names = [a.name for a in axes]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(f"--set {dup[0]} is given twice: give each parameter once")
    if len(axes) > 2:
        raise SweepError(f"{len(axes)} --set axes: a sweep has one axis (a line plot) or two "
                         "(a heat map); run one sweep per value of the others")
    size = int(np.prod([len(a.values) for a in axes]))
    if size > max_variants:
        raise SweepError(f"the grid has {size} variants, more than --max-variants {max_variants}: "
                         "give a larger --max-variants to run it anyway")
    return size


def _element(spec: mujoco.MjSpec, name: str):
    for kind in ("body", "joint", "geom", "actuator", "site", "equality"):
        el = getattr(spec, kind)(name)
        if el is not None:
            return kind, el
    return None, None


def apply(spec: mujoco.MjSpec, axis: Axis, value: float, base: Path, aliases: dict) -> None:
    """Set one axis value on ``spec`` (raises SweepError naming the element or field)."""
    if axis.name in aliases:
        aliases[axis.name](spec, value)
        return
    kind, el = _element(spec, axis.element)
    if el is None:
        raise SweepError(f"{base}: no body, joint, geom or actuator named {axis.element!r}")
    current = _number_field(el, kind, axis, base)
    if isinstance(current, (int, float)) and not isinstance(current, bool):
        if axis.index not in (None, 0):
            raise SweepError(f"{base}: {kind} {axis.element!r} field {axis.field!r} is a scalar")
        setattr(el, axis.field, value)
        return
    arr = np.array(current, dtype=float)
    if arr.ndim != 1:
        raise SweepError(f"{base}: field {axis.name} is not a number or a vector")
    i = 0 if axis.index is None else axis.index
    if i >= arr.size:
        raise SweepError(f"{base}: {axis.name}: index {i} out of range (size {arr.size})")
    arr[i] = value
    setattr(el, axis.field, arr)


def _number_field(el, kind: str, axis: Axis, base: Path):
    """The current value of a numeric field, or SweepError naming what is wrong."""
    if not hasattr(el, axis.field) or axis.field.startswith("_"):
        fields = sorted(f for f in dir(el) if not f.startswith("_") and not callable(getattr(el, f)))
        raise SweepError(f"{base}: {kind} {axis.element!r} has no field {axis.field!r} "
                         f"(fields: {', '.join(fields)})")
    current = getattr(el, axis.field)
    if isinstance(current, bool) or isinstance(current, str) or current is None:
        raise SweepError(f"{base}: {kind} {axis.element!r} field {axis.field!r} is not a number")
    return current


def variant_spec(base: Path, axes: list[Axis], combo, aliases: dict) -> mujoco.MjSpec:
    """The base MJCF with one grid point's values set."""
    spec = mujoco.MjSpec.from_file(str(base))
    for axis, value in zip(axes, combo):
        apply(spec, axis, value, base, aliases)
    return spec


def label(axes: list[Axis], combo) -> str:
    return ", ".join(f"{a.name}={v:g}" for a, v in zip(axes, combo))


def write_variant(spec: mujoco.MjSpec, path: Path, base: Path, what: str) -> None:
    """Compile (one-line error naming the variant) and write the variant's MJCF."""
    from .core.modelcheck import check_plausible
    try:
        model = spec.compile()
    except ValueError as exc:
        raise ModelError(base, f"variant {what} does not compile: {' '.join(str(exc).split())}") from None
    try:
        check_plausible(model, None)
    except ModelError as exc:
        raise ModelError(base, f"variant {what} {exc.message}") from None
    path.write_text(spec_to_xml(spec, f"variant {what}"))


def preflight(system, base: Path, axes: list[Axis]) -> None:
    """Each axis's end values applied alone to the base and validated, before any simulation."""
    with tempfile.TemporaryDirectory(prefix=".sweep-check-") as tmp:
        for axis in axes:
            for value in sorted({axis.values[0], axis.values[-1]}):
                spec = mujoco.MjSpec.from_file(str(base))
                apply(spec, axis, value, base, system.sweep_aliases)
                what = f"{axis.name}={value:g}"
                path = Path(tmp) / "check.xml"
                try:
                    write_variant(spec, path, base, what)
                    system.load(path)
                except OutsideAnalyticModel:
                    pass                        # reported per variant, with exit status 3
                except ModelError as exc:
                    msg = exc.message.replace(f"variant {what} ", "")
                    raise SweepError(f"{base}: variant {what}: {msg}") from None


def _run_variant(task):
    """One grid point: build, validate, run; a failure is a row saying why."""
    system_name, base, axes, combo, folder, index, scenario = task
    from .core.harness import run
    from .systems import get_system
    t0 = time.perf_counter()
    system = get_system(system_name)
    name = f"variant_{index:04d}.xml"
    what = label(axes, combo)
    row = {"variant": f"variants/{name}", "status": "ok", "error": ""}
    try:
        write_variant(variant_spec(Path(base), axes, combo, system.sweep_aliases),
                      Path(folder) / name, Path(base), what)
        records = run(system, [Path(folder) / name], [scenario], quick=True, checks=True).records
    except OutsideAnalyticModel as exc:
        row.update(status="outside", error=exc.message)
        records = []
    except CrossvalError as exc:
        row.update(status="error", error=str(exc).replace(str(folder) + "/", "variants/"))
        records = []
    if records and any(r.verdict == "outside" for r in records):
        row["status"] = "outside"
        row["error"] = "; ".join(f"{r.metric} = {r.value:.3g} ({r.note})" for r in records
                                 if r.verdict == "outside")
    elif records and not all(r.passed for r in records):
        row["status"] = "fail"
    row["passed"] = row["status"] == "ok"
    limits = {}
    for r in records:
        key = f"{r.candidate}_vs_{r.reference}:{r.metric}"
        row[key] = r.value
        if r.tolerance is not None:
            limits[key] = (r.tolerance, r.bound)
    row["wall_s"] = time.perf_counter() - t0
    return row, limits


#: worst outcome first; the exit status of a sweep is that of its worst variant
SEVERITY = {"error": 2, "outside": 3, "fail": 1, "ok": 0}


def exit_status(rows) -> int:
    for status in ("error", "outside", "fail"):
        if any(r["status"] == status for r in rows):
            return SEVERITY[status]
    return 0


def run_sweep(system, base: Path, axes: list[Axis], scenario: str, out: Path, *, jobs: int = 1,
              scheduler: str | None = None, progress=None, force: bool = False,
              max_variants: int = MAX_VARIANTS) -> list[dict]:
    """Check, run and write a sweep; return its rows (one per grid point, in grid order)."""
    from .core.harness import check_budget
    from .core.outputs import OutputFolder

    if jobs < 1:
        raise SweepError(f"--jobs must be at least 1, not {jobs}")
    check_axes(axes, max_variants)
    client = _connect(scheduler) if scheduler else None
    try:
        params = system.load(base)          # every file check first: MjSpec reads includes too
        check_inputs_outside(Path(base), Path(out))
        sc = system.scenarios(params, True)[scenario]
        check_budget(system, [Path(base)], [sc])
        preflight(system, Path(base), axes)
        # derive and compile once in this process: the forked workers inherit it
        system.prepare(params, system.sides(params, [Path(base)], sc, True))
        with OutputFolder(out, tool="crossval sweep", force=force) as folder:
            variants = folder.staging / "variants"
            variants.mkdir()
            combos = list(itertools.product(*(a.values for a in axes)))
            tasks = [(system.name, str(base), axes, c, str(variants), i, scenario)
                     for i, c in enumerate(combos)]
            done = _execute(tasks, jobs, client, progress)
            rows = [row for row, _ in done]
            limits = {k: v for _, lim in done for k, v in lim.items()}
            for row, combo in zip(rows, combos):
                for a, v in zip(axes, combo):
                    row[a.name] = v
            _write(folder.staging, rows, limits, axes, system.name, scenario, Path(base), jobs,
                   scheduler)
            folder.commit()
    finally:
        if client is not None:
            client.close()
    return rows


def check_inputs_outside(base: Path, out: Path) -> None:
    """Refuse a base MJCF (or a file it includes or reads) inside the output folder: the sweep
    would write over its own input (``--model DIR/variants/variant_0000.xml --out DIR``)."""
    from .core.modelfile import check_confined
    target = Path(os.path.realpath(out))
    for f in [base, *check_confined(base, allow_outside=True)]:
        real = Path(os.path.realpath(f))
        if real == target or target in real.parents:
            what = f"--model {base}" + ("" if f == base else f": the file it reads, {f},")
            raise SweepError(f"{what} is inside the output folder {out}: the sweep would write "
                             "over its own input; copy it elsewhere or choose another --out")


_ADDRESS = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s/:]+(:\d+)?/?$")


def _connect(scheduler: str):
    if not _ADDRESS.match(scheduler):
        raise SweepError(f"--scheduler {scheduler!r}: not a scheduler address (expected e.g. "
                         "tcp://host:8786)")
    try:
        from dask.distributed import Client
    except ImportError:
        raise SweepError("--scheduler needs dask.distributed: pip install 'rolling-crossval[dask]'") from None
    try:
        return Client(scheduler, timeout="3s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: "
                         f"{' '.join(str(exc).split())}") from None


def _execute(tasks, jobs, client, progress):
    if client is not None:
        futures = client.map(_run_variant, tasks, pure=False)
        out = []
        for f in futures:
            out.append(f.result())
            if progress:
                progress(f"variant {len(out)}/{len(tasks)}")
        return out
    from functools import partial

    from .core import scheduler
    count = iter(range(1, len(tasks) + 1))
    done = scheduler.execute(
        [scheduler.Job(i, partial(_run_variant, t)) for i, t in enumerate(tasks)], jobs,
        (lambda key, value, s: progress(f"variant {next(count)}/{len(tasks)}")) if progress else None,
        after_fork=_import_plots)
    for i, value in done.items():            # a variant whose worker died: a row that says so
        if isinstance(value, scheduler.Failed) and isinstance(value.error, CrossvalError):
            done[i] = _failed_row(tasks[i], value.error)
    scheduler.raise_failed(done)
    return [done[i] for i in range(len(tasks))]


def _failed_row(task, exc: CrossvalError) -> tuple[dict, dict]:
    """The row of a variant that did not return (its worker died): the error says how.

    Its variant file, which the worker may have been writing, is removed: nothing half
    written is committed. Its wall time is unknown (None).
    """
    folder, index = Path(task[4]), task[5]
    name = f"variant_{index:04d}.xml"
    (folder / name).unlink(missing_ok=True)
    return {"variant": f"variants/{name}", "status": "error",
            "error": f"{label(task[2], task[3])}: {exc.message}", "passed": False,
            "wall_s": None}, {}


def _import_plots() -> None:
    """matplotlib, imported while the workers simulate (the plots need it, they do not)."""
    import crossval.sweep_plots  # noqa: F401


def _write(folder: Path, rows, limits, axes, system: str, scenario: str, base: Path, jobs,
           scheduler) -> None:
    from .sweep_plots import write_plots

    keys = [a.name for a in axes] + ["variant", "status", "passed", "error", "wall_s"]
    metrics = sorted({k for r in rows for k in r} - set(keys))
    with open(folder / "sweep.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys + metrics)
        w.writeheader()
        w.writerows(rows)
    (folder / "sweep.json").write_text(json.dumps(
        {"system": system, "scenario": scenario, "base": str(base), "jobs": jobs,
         "scheduler": scheduler, "axes": [{"name": a.name, "values": list(a.values)} for a in axes],
         "tolerances": {k: {"limit": v[0], "bound": v[1]} for k, v in sorted(limits.items())},
         "rows": rows}, indent=1))
    write_plots(folder, rows, axes, metrics, limits, jobs or 1, base=base)
