"""The variants shipped in models_xml/variants, cross-validated for the report.

Each file is recognised by its required names and run with its system's
quick cross-validation of every scenario.  A file the analytic model cannot
represent is listed as outside the analytic model, with the reason.
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from .errors import OutsideAnalyticModel
from .parallel import run_tasks
from .records import ReportSection
from .systems import get_system, recognise, run_quick

VARIANTS = Path(__file__).resolve().parents[1] / "models_xml" / "variants"


def _first_comment_line(path: Path) -> str:
    for line in path.read_text().splitlines():
        if "VARIANT" in line:
            return line.split(":", 1)[-1].strip()
    return ""


def _run(path: str):
    system = get_system(recognise(path))
    try:
        return system.NAME, run_quick(system, path, None), None
    except OutsideAnalyticModel as exc:
        return system.NAME, [], exc.message


def report_variants(out_dir: Path, folder: Path = VARIANTS, jobs: int = 1, progress=None) -> ReportSection:
    start = time.perf_counter()
    files = sorted(Path(folder).glob("*.xml"))
    results = run_tasks(_run, [str(f) for f in files], jobs,
                        (lambda t: progress(f"variant {Path(t).stem}")) if progress else None)
    lines = ["Files in `models_xml/variants/`, each recognised by its required names and "
             "cross-validated with its system's quick check of every scenario and the system's "
             "thresholds. *Tightest case* is the judged case closest to its tolerance.", "",
             "| variant | system | what differs | cases passed | tightest case: value / tolerance "
             "| verdict |", "|---|---|---|---|---|---|"]
    cases = []
    for f, (system, records, outside) in zip(files, results):
        cases += [replace(r, model=f"variants/{f.name}") for r in records]
        what = _first_comment_line(f)
        if outside:
            lines.append(f"| {f.stem} | {system} | {what} | - | - | outside the analytic model: "
                         f"{outside} |")
            continue
        judged = [r for r in records if r.tolerance and r.bound == "max"]
        tight = max(judged, key=lambda r: r.value / r.tolerance, default=None)
        tight_txt = (f"{tight.scenario} {tight.candidate} {tight.metric} = {tight.value:.2e} / "
                     f"{tight.tolerance:.2e}" if tight else "-")
        ok = sum(r.passed for r in records)
        lines.append(f"| {f.stem} | {system} | {what} | {ok}/{len(records)} | {tight_txt} | "
                     f"{'pass' if ok == len(records) else '**FAIL**'} |")
    wall = time.perf_counter() - start
    lines += ["", f"Run time {wall:.1f} s with {jobs} process(es)."]
    return ReportSection("variants", "Parameter variants", "\n".join(lines), [], cases, [], wall)
