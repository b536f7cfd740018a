"""The equation-level check as text: the terminal table and the report's Markdown section."""
from __future__ import annotations

from .. import markdown as md
from ..contract import Headline
from .records import SCENARIO, EquationRecord, EquationReport

HEADING = "Equations of motion against MuJoCo's"
COLUMNS = ["model", "twin", "equation", "kind", "residual", "unit", "relative", "tolerance",
           "verdict"]


def verdict(r: EquationRecord) -> str:
    if r.defect_here:
        return "defect named" if r.passed else "FAIL (defect not named)"
    return "ok" if r.passed else "FAIL"


def _cells(r: EquationRecord) -> list[str]:
    rel = "-" if r.kind == "kinematics" and r.judged.startswith("largest constraint") else f"{r.relative:.1e}"
    tol = f"<= {r.tolerance:.1e}"
    return [r.model, r.twin, r.equation, r.kind, f"{r.residual_max:.2e}", r.unit, rel, tol,
            verdict(r)]


def counts(report: EquationReport) -> tuple[int, int, int]:
    """(agree, deliberately wrong models whose defect is named, fail)."""
    ok = sum(1 for r in report.records if r.passed and not r.defect_here)
    named = sum(1 for r in report.records if r.passed and r.defect_here)
    return ok, named, len(report.records) - ok - named


def closing(report: EquationReport) -> str:
    ok, named, bad = counts(report)
    return (f"{report.system}: {len(report.records)} records over {report.states} random states "
            f"per model (+{report.along} per scenario along its reference run, seed "
            f"{report.seed}): {ok} agree, {named} name the defect of a deliberately wrong "
            f"model, {bad} fail ({report.wall_s:.1f} s)")


def table(report: EquationReport, quiet: bool = False) -> str:
    """The terminal table: a row per record, each flagged term's sentence under it."""
    rows = [COLUMNS] + [_cells(r) for r in report.records]
    widths = [max(len(row[i]) for row in rows) for i in range(len(COLUMNS))]
    lines = []
    for k, row in enumerate(rows):
        lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip())
        if k and not quiet:
            r = report.records[k - 1]
            lines += [f"    - {t.text}" for t in r.flagged]
            if not r.passed and not r.flagged:
                lines.append(f"    - {r.text}")
    return "\n".join(lines)


def intro(report: EquationReport) -> str:
    """The section's opening (Markdown): what the check compares, and its tally."""
    ok, named, bad = counts(report)
    return "\n".join([
        f"### {HEADING}", "",
        f"Each analytic model's equations of motion are compared with MuJoCo's own at "
        f"{report.states} seeded random states per model and {report.along} states along each "
        f"scenario's reference run: MuJoCo's joint-space inertia and forces projected on the "
        f"model's admissible motions, r = J^T (M qacc + qfrc_bias - qfrc_passive - "
        f"qfrc_actuator), where ideal contact and constraint forces drop out, so contact "
        f"softness, the solver and the timestep do not enter. The residual of each equation is "
        f"split into the configuration, input, velocity (odd: damping; even: Coriolis and "
        f"centrifugal) and inertia terms by evaluation at structured states; the kinematic "
        f"records check that the model's velocities satisfy MuJoCo's constraints and that the "
        f"state map is consistent. Random states: {report.box}.", "",
        f"**{ok} records agree, {named} name the defect of a deliberately wrong model, {bad} "
        f"fail** ({report.wall_s:.1f} s of computation)."])


def rows(report: EquationReport) -> list[list[str]]:
    """The table's cells, one row per record (:data:`COLUMNS`)."""
    return [_cells(r) for r in report.records]


def named(report: EquationReport) -> list[str]:
    """One sentence per named term (and per failing record without one)."""
    out = [f"{r.model} against {r.twin}: {t.text}" for r in report.records for t in r.flagged]
    out += [f"{r.model} against {r.twin}, {r.equation}: {r.text}" for r in report.records
            if not r.passed and not r.flagged]
    return out


def markdown(report: EquationReport) -> str:
    """The whole section as Markdown (the intro, the table, the named terms)."""
    out = [intro(report), ""] + md.table(COLUMNS, rows(report))
    terms = named(report)
    if terms:
        out += ["", "Named terms:", ""] + [f"- {t}" for t in terms]
    return "\n".join(out)


def headline(report: EquationReport) -> Headline:
    """The summary table's row: the correct models' dynamics record nearest its tolerance (the
    rounding tolerance, or ten times the stated difference bound where the map is differenced),
    over every state the check drew."""
    dyn = [r for r in report.records if r.kind == "dynamics" and not r.expected_defect]
    worst = max(dyn, key=lambda r: r.value / r.tolerance)
    return Headline(report.system, SCENARIO, "largest relative residual of a correct model's "
                    "equations (MuJoCo's projected on the model's motions)", worst.value, "1",
                    "rounding of the terms", worst.tolerance, "aim", worst.note)
