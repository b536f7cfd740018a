"""Command line: ``crossval report`` and ``crossval run``.

Exit status: 0 all judged cases pass, 1 some case fails its tolerance,
2 bad input (unknown system or scenario, unusable MJCF, simulation error),
3 the MJCF is valid but outside what the analytic model represents,
4 an unexpected internal error (a bug: please report it with the traceback).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .errors import CrossvalError, OutsideAnalyticModel
from .systems import SYSTEM_MODULES, get_system

EPILOG = """\
examples:
  crossval report --out report                      all bundled systems
  crossval report --out report --system shell_pendulum
  crossval run shell_pendulum --scenario open_loop --model my_variant.xml --json cases.json
  crossval sweep shell_pendulum --set pendulum.mass=1:4:7 --out sweep_mass --jobs 2
  crossval sweep shell_pendulum --set shell.radius=0.2:0.3:3 --set pendulum.ipos[2]=-0.05:-0.1:3

An MJCF variant is run with its own parameters: the analytic models read masses,
inertias, radius, pendulum offset and damping from the file. A file the analytic
model cannot represent is an error that says why, never a pass.
"""


class _Progress:
    """A tqdm progress bar on stderr when it is a terminal (and not --quiet)."""

    def __init__(self, quiet: bool):
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar = None

    def start(self, total: int | None, desc: str) -> None:
        if self.enabled:
            from tqdm import tqdm
            self.close()
            self.bar = tqdm(total=total, desc=desc, file=sys.stderr, unit="run", leave=True)

    def __call__(self, label: str) -> None:
        if self.enabled:
            if self.bar is None:
                self.start(None, "crossval")
            self.bar.set_postfix_str(label, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _table(records) -> str:
    rows = [("scenario", "reference", "candidate", "metric", "value", "tolerance", "")]
    for r in records:
        tol = "-" if r.tolerance is None else ("≥" if r.bound == "min" else "≤") + f"{r.tolerance:.3g}"
        verdict = "-" if r.tolerance is None and r.passed else "ok" if r.passed else "FAIL"
        rows.append((r.scenario, r.reference, r.candidate, r.metric, f"{r.value:.3e}", tol, verdict))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in rows)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crossval",
        description="Cross-validate analytic Euler-Lagrange models of rolling robots against "
                    "their MuJoCo twins, under identical (zero-order-hold) inputs.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("report", help="write summary.json, report.md, index.html and figures",
                       description="Run every scenario of the bundled models and write the "
                                   "agreement report into DIR.")
    r.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    r.add_argument("--system", choices=sorted(SYSTEM_MODULES), action="append",
                   help="only this system (repeatable; default: all)")
    r.add_argument("--jobs", type=int, default=None, help="processes (default: all cores)")
    r.add_argument("--no-variants", action="store_true",
                   help="skip the models_xml/variants section (it is skipped with --system too)")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    q = sub.add_parser("run", help="cross-validate one system on one MJCF file",
                       description="Run one system's scenario(s) on an MJCF file (parameters "
                                   "taken from that file), print the agreement table and exit "
                                   "non-zero when a threshold fails.")
    q.add_argument("system", choices=sorted(SYSTEM_MODULES))
    q.add_argument("--scenario", default=None, help="scenario name (default: all of the system)")
    q.add_argument("--model", type=Path, default=None, help="MJCF file (default: the bundled one)")
    q.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the case records")
    q.add_argument("--jobs", type=int, default=1, help="processes (default: 1)")
    q.add_argument("--quiet", action="store_true", help="no progress line")
    w = sub.add_parser("sweep", help="cross-validate a grid of parameter variants",
                       description="Build variants of a base MJCF with MjSpec, cross-validate each, "
                                   "and write sweep.csv, sweep.json, plots/ and variants/ into DIR. "
                                   "ELEMENT is a body, joint, geom or actuator name; FIELD an MjSpec "
                                   "attribute (mass, ipos[2], inertia[1], damping, size[0], ...); "
                                   "N values from START to STOP inclusive. Two --set give a grid "
                                   "(heat maps).",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    w.add_argument("system", choices=sorted(SYSTEM_MODULES))
    w.add_argument("--set", dest="sets", action="append", required=True,
                   metavar="ELEMENT.FIELD=START:STOP:N", help="a swept parameter (repeatable)")
    w.add_argument("--scenario", default=None, help="scenario (default: the system's first)")
    w.add_argument("--model", type=Path, default=None, help="base MJCF (default: the bundled one)")
    w.add_argument("--out", type=Path, default=Path("sweep"), metavar="DIR", help="output folder")
    w.add_argument("--jobs", type=int, default=None, help="local processes (default: all cores)")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster (needs the [dask] extra)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    progress = _Progress(args.quiet)
    try:
        if args.command == "report":
            return _report(args, progress)
        if args.command == "sweep":
            return _sweep(args, progress)
        return _run(args, progress)
    except OutsideAnalyticModel as exc:
        progress.close()
        print(f"crossval: outside the analytic model: {exc}", file=sys.stderr)
        return 3
    except CrossvalError as exc:
        progress.close()
        print(f"crossval: error: {exc}", file=sys.stderr)
        return 2
    except Exception:
        progress.close()
        import traceback
        traceback.print_exc()
        print("crossval: internal error (exit 4): the traceback above is a bug", file=sys.stderr)
        return 4
    finally:
        progress.close()


def _run(args, progress) -> int:
    system = get_system(args.system)
    if args.scenario is not None and args.scenario not in system.SCENARIOS:
        print(f"crossval: error: system {args.system} has no scenario {args.scenario!r} "
              f"(choose from {', '.join(system.SCENARIOS)})", file=sys.stderr)
        return 2
    kwargs = {"progress": progress} if "progress" in system.run.__code__.co_varnames else {}
    if "jobs" in system.run.__code__.co_varnames:
        kwargs["jobs"] = args.jobs
    records = system.run(args.model, args.scenario, **kwargs)
    progress.close()
    print(_table(records))
    if args.json:
        args.json.write_text(json.dumps({"cases": [r.to_json() for r in records]}, indent=1))
    failed = [r for r in records if not r.passed]
    print(f"{len(records) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


def _report(args, progress) -> int:
    from .report import write_report

    names = args.system or list(SYSTEM_MODULES)
    start = time.perf_counter()
    sections = []
    for name in names:
        system = get_system(name)
        kwargs = {}
        if "progress" in system.report.__code__.co_varnames:
            kwargs["progress"] = progress
        if "jobs" in system.report.__code__.co_varnames:
            kwargs["jobs"] = args.jobs
        t0 = time.perf_counter()
        sections.append(system.report(args.out, **kwargs))
        progress.close()
        if not args.quiet:
            print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    if not args.system and not args.no_variants:
        from .parallel import default_jobs
        from .variants import report_variants
        sections.append(report_variants(args.out, jobs=args.jobs or default_jobs(),
                                        progress=progress))
    summary = write_report(args.out, sections, time.perf_counter() - start)
    progress.close()
    n = len(summary["cases"])
    bad = [c for c in summary["cases"] if not c["passed"]]
    print(f"wrote {args.out}/report.md, index.html, summary.json: {n - len(bad)} of {n} cases pass "
          f"({summary['wall_s']:.1f} s)")
    for c in bad:
        print(f"  FAIL {c['system']}/{c['scenario']}: {c['candidate']} vs {c['reference']} "
              f"{c['metric']} = {c['value']:.3e} (tolerance {c['tolerance']})")
    return 1 if bad else 0


def _sweep(args, progress) -> int:
    from .parallel import default_jobs
    from .sweep import parse_set, run_sweep

    system = get_system(args.system)
    axes = [parse_set(s) for s in args.sets]
    base = args.model or system.DEFAULT_MODEL
    scenario = args.scenario or system.SCENARIOS[0]
    n = 1
    for a in axes:
        n *= len(a.values)
    progress.start(n, f"sweep {args.system}")
    t0 = time.perf_counter()
    rows = run_sweep(system, base, axes, scenario, args.out,
                     jobs=default_jobs() if args.jobs is None else args.jobs,
                     scheduler=args.scheduler, progress=progress)
    progress.close()
    bad = sum(not r["passed"] for r in rows)
    print(f"wrote {args.out}/sweep.csv, sweep.json, plots/, variants/: {len(rows) - bad} of "
          f"{len(rows)} variants pass ({time.perf_counter() - t0:.1f} s)")
    return 1 if bad else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
