"""The variants shipped in models_xml/variants, cross-validated for the report.

Each file is recognised by its required names and run with its system's
quick cross-validation of every scenario.  A file the analytic model cannot
represent is listed as outside the analytic model, with the reason, and counted:
it has a case (:func:`refused_case`, verdict ``outside``).  A file meant to be
outside says so on a header line ``EXPECTED: outside`` (:func:`expected_outside`):
its outside cases carry ``expected``, shown "outside, as expected".
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from .core.errors import OutsideAnalyticModel
from .core.records import CaseRecord
from .core.harness import Plan, plan, run_many
from .core.resources import model_path
from .systems import get_system, recognise


def variants_dir() -> Path:
    return model_path("variants")


def declared(path: Path) -> str:
    """What differs, as the file's header says it: the ``VARIANT ...: what differs`` line and the
    lines that continue it (up to a blank line, a line opening with ``(`` or an ``EXPECTED:`` line),
    whole (empty if there is none)."""
    lines = Path(path).read_text().splitlines()
    for i, line in enumerate(lines):
        if "VARIANT" in line:
            text = [line.split(":", 1)[-1].strip()]
            for more in lines[i + 1:]:
                s = more.strip()
                if not s or s.startswith(("(", "EXPECTED:", "-->")):
                    break
                text.append(s)
            return " ".join(t for t in text if t)
    return ""


def expected_outside(path: Path) -> bool:
    """Whether the file declares, on a header line ``EXPECTED: outside ...``, that it is meant to be
    outside the analytic model (a demonstration of the premise check)."""
    for line in Path(path).read_text().splitlines():
        key, _, value = line.strip().partition(":")
        if key == "EXPECTED":
            return value.split()[:1] == ["outside"]
    return False


def refused_case(system: str, path: Path, reason: str) -> CaseRecord:
    """The case of a file refused at load (outside the analytic model): one premise left, none allowed."""
    return CaseRecord(system, "load", "model_premise", "mjcf", "premises_left_count", 1.0, 0.0, False, 0.0,
                      "max", f"the analytic model's premises, checked when the file is read: {reason}",
                      f"variants/{path.name}", True)


@dataclass(frozen=True)
class Outside:
    """A variant file refused at load: outside its system's analytic model."""

    system: str
    reason: str


def variant_plans(folder: Path | None = None) -> list[tuple[Path, Plan | Outside]]:
    """Each file of ``folder`` with its quick plan, or the reason it is outside the analytic model."""
    out = []
    for f in sorted(Path(folder or variants_dir()).glob("*.xml")):
        system = get_system(recognise(f))
        try:
            out.append((f, plan(system, [f], quick=True, checks=True)))
        except OutsideAnalyticModel as exc:
            out.append((f, Outside(system.name, exc.message)))
    return out


def outcome(entry: Plan | Outside, result=None) -> tuple[str, list, str | None]:
    """``(system name, records, outside reason or None)`` of a planned (and run) variant."""
    if isinstance(entry, Outside):
        return entry.system, [], entry.reason
    if isinstance(result, OutsideAnalyticModel):
        return entry.system.name, [], result.message
    if isinstance(result, BaseException):
        raise result
    return entry.system.name, result.records, None


def variant_rows(folder: Path | None = None, jobs: int = 1, progress=None):
    """Run every file of ``folder`` on one pool; return ``(cases, markdown, wall)``."""
    planned = variant_plans(folder)
    plans = [e for _, e in planned if isinstance(e, Plan)]
    results = run_many(plans, jobs, progress=progress)
    it = iter(results)
    done = [outcome(e, next(it) if isinstance(e, Plan) else None) for _, e in planned]
    wall = sum(r.wall_s for r in results if not isinstance(r, BaseException))
    return section([f for f, _ in planned], done, wall, jobs)


def section(files: list[Path], done: list[tuple[str, list, str | None]], wall: float, jobs: int):
    """The variants' cases and markdown table: ``(cases, markdown, wall)``."""
    lines = ["Files in `models_xml/variants/`, each recognised by its required names and "
             "cross-validated with its system's quick check of every scenario and the system's "
             "thresholds. *Tightest case* is the judged case closest to its tolerance.", "",
             "| variant | system | what differs | cases passed | tightest case: value / tolerance "
             "| verdict |", "|---|---|---|---|---|---|"]
    cases = []
    for f, (system, records, outside) in zip(files, done):
        meant = expected_outside(f)
        records = [replace(r, model=f"variants/{f.name}", expected=meant and r.verdict == "outside")
                   for r in (records if not outside else [refused_case(system, f, outside)])]
        cases += records
        what = declared(f).replace("|", "\\|")
        if outside:
            lines.append(f"| {f.stem} | {system} | {what} | - | - | outside the analytic model"
                         f"{', as expected' if meant else ''}: {outside.replace('|', '/')} |")
            continue
        judged = [r for r in records if r.tolerance and r.bound == "max"]
        tight = max(judged, key=lambda r: r.value / r.tolerance, default=None)
        tight_txt = (f"{tight.scenario} {tight.candidate} {tight.metric} = {tight.value:.2e} / "
                     f"{tight.tolerance:.2e}" if tight else "-")
        ok = sum(r.passed for r in records)
        left = [r for r in records if r.verdict == "outside"]
        verdict = ("pass" if ok == len(records) else
                   ("outside the analytic model" + (", as expected" if all(r.expected for r in left) else ""))
                   if left and not any(r.verdict == "fail" for r in records) else "**FAIL**")
        lines.append(f"| {f.stem} | {system} | {what} | {ok}/{len(records)} | {tight_txt} | {verdict} |")
    lines += ["", f"Compute time {wall:.1f} s, summed over the variants' simulations and checks "
              f"(run on one pool of {jobs} process(es), shared with the rest of the report)."]
    return cases, "\n".join(lines), wall
