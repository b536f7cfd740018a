"""``crossval report``: run every bundled system, write summary.json, report.md, index.html, figures.

The systems run through the one harness (:func:`crossval.core.harness.run`);
each contributes its figures and prose through the System contract, and the
core renderer (:mod:`crossval.core.render`) draws the summary, the case and
errata tables and the page.
"""
from __future__ import annotations

import json
import platform
import re
import time
from pathlib import Path

import mujoco
import numpy as np
import scipy

from .core.harness import RunResult, plan, run_many
from .core.render import Report, Section, render_html, render_markdown
from .systems import get_system

TITLE = "Cross-validation report"


def anchor(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "-", name)


def system_section(result: RunResult, out_dir: Path, animations=(), jobs: int = 1,
                   posters=None, captions=None) -> Section:
    """Run the system's figures and prose into a report section.

    A system that lists its figures as parts (:meth:`System.figure_parts`) gets them drawn
    on up to ``jobs`` processes (:func:`crossval.core.drawing.draw_parts`).
    """
    from .core.drawing import draw_parts
    system = result.system
    parts = system.figure_parts(result)
    figs = draw_parts(parts, out_dir, jobs) if parts else system.figures(result, out_dir)
    text = system.section(result)
    headlines = list(text.headlines)
    if result.equations is not None:
        from .core.equations.render import headline
        headlines.append(headline(result.equations))
    return Section(system.name, system.title, anchor(system.name), text.prose, result.records,
                   result.checks.errata, headlines, figs, list(animations), result.wall_s,
                   dict(posters or {}), dict(captions or {}), equations=result.equations)


def _clip(system, result, out_dir: Path, log) -> tuple[list[str], dict, dict]:
    """One short clip of the system's animated scenario (its finished run, not a re-run), with a
    poster frame: ``(names, posters, captions)``."""
    from .animation import REPORT_FRAMES, caption, render
    sc = system.animated_scenario
    if sc is None or sc not in result.scenarios:
        return [], {}, {}
    name, poster = f"{system.name}_{sc}.mp4", f"{system.name}_{sc}_poster.png"
    t0 = time.perf_counter()
    try:
        info = render(system, result, sc, out_dir / name, max_frames=REPORT_FRAMES, poster=out_dir / poster)
    except (RuntimeError, ImportError, OSError) as exc:    # no headless OpenGL, no encoder
        from .core.errors import UsageError
        raise UsageError(f"--animations: rendering {system.name} failed ({' '.join(str(exc).split())}); "
                         "it needs headless OpenGL (MUJOCO_GL=egl or osmesa): run without "
                         "--animations, or install it") from None
    if info is None:
        return [], {}, {}
    if log:
        log(f"{system.name}: animation {info.n_frames} frames in {time.perf_counter() - t0:.1f} s")
    return [name], {name: poster}, {name: caption(system, sc, info)}


def environment() -> dict[str, str]:
    return {"MuJoCo": mujoco.__version__, "NumPy": np.__version__, "SciPy": scipy.__version__,
            "Python": platform.python_version()}


def summary(report: Report) -> dict:
    """The stable ``summary.json`` layout."""
    cases = [c for s in report.sections for c in s.cases]
    env = report.environment
    return {
        "mujoco_version": env["MuJoCo"], "numpy_version": env["NumPy"],
        "scipy_version": env["SciPy"], "python_version": env["Python"],
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "wall_s": report.wall_s,
        "passed": all(c.passed for c in cases),
        "systems": {s.system: {"wall_s": s.wall_s, "figures": s.figures,
                               "passed": all(c.passed for c in s.cases)} for s in report.sections},
        "headlines": [h.to_json() for s in report.sections for h in s.headlines],
        "cases": [c.to_json() for c in cases],
        "errata": [e.to_json() for s in report.sections for e in s.errata],
        # the equation-level check of each system (the layout of `crossval equations --json`)
        "equations": [s.equations.to_json() for s in report.sections if s.equations is not None],
    }


def _import_figures() -> None:
    """matplotlib, imported while the workers simulate (the figures need it, they do not)."""
    import crossval.core.figures  # noqa: F401


def build(names, out_dir: Path, *, jobs: int, variants: bool, progress=None, log=None,
          animations: bool = False, equation_states: int = 1000) -> Report:
    """Run the systems (and the variants) on one pool and assemble the report.

    Every simulation and check of every system and variant goes into one pool,
    longest first; a system's figures are drawn here, in the parent process, as
    soon as its runs are complete, while the workers go on with the others.
    Figures go into ``out_dir``.
    """
    from .variants import Outside, outcome, section, variant_plans

    start = time.perf_counter()
    systems = [get_system(name) for name in names]
    plans = [plan(s, checks=True, studies=True, equations=True, equation_states=equation_states)
             for s in systems]
    planned = variant_plans() if variants else []
    plans += [e for _, e in planned if not isinstance(e, Outside)]
    sections: dict[int, Section] = {}
    variant_results: dict[int, object] = {}

    def on_result(i, result):
        if i >= len(systems):
            variant_results[i] = result
            return
        if isinstance(result, BaseException):
            raise result
        clips, posters, captions = _clip(systems[i], result, out_dir, log) if animations else ([], {}, {})
        t0 = time.perf_counter()
        sections[i] = system_section(result, out_dir, clips, jobs, posters, captions)
        if log:
            log(f"{names[i]}: {result.wall_s:.1f} s of simulation and checks, figures "
                f"{time.perf_counter() - t0:.1f} s")

    # the systems' simulations first (their figures are drawn while the variants run)
    run_many(plans, jobs, on_result, progress, ranks=[0 if i < len(systems) else 1
                                                      for i in range(len(plans))],
             after_fork=_import_figures)
    out = [sections[i] for i in range(len(systems))]
    if variants:
        results = iter(variant_results[i] for i in sorted(variant_results))
        done = [outcome(e, None if isinstance(e, Outside) else next(results)) for _, e in planned]
        cases, prose, wall = section([f for f, _ in planned], done,
                                     sum(r.wall_s for r in variant_results.values()
                                         if not isinstance(r, BaseException)), jobs)
        out.append(Section("variants", "Parameter variants", "variants", prose, cases, [],
                           [], [], [], wall, per_file=True))
    return Report(TITLE, out, environment(), time.perf_counter() - start,
                  [s.citation for s in systems])


def write(report: Report, out_dir: Path) -> dict:
    """Write summary.json, report.md and index.html into ``out_dir``; return the summary."""
    data = summary(report)
    (out_dir / "summary.json").write_text(json.dumps(data, indent=1))
    (out_dir / "report.md").write_text(render_markdown(report))
    (out_dir / "index.html").write_text(render_html(report))
    return data
