"""Command line: ``crossval report``, ``run``, ``equations``, ``sweep``, ``animate``, ``models``
and ``cache``.

Exit status: 0 all judged cases pass, 1 some case fails its tolerance,
2 bad input or an error of the environment, in one line (unknown system or
scenario, unusable MJCF or input file, simulation error, a budget exceeded, a
cache folder others may write, a worker killed, a full disk), 3 the MJCF, or
the run, is outside what the analytic model represents (a premise such as
rolling without slip or the pendulum below horizontal is left), 4 an unexpected
internal error (a bug: please report it with the traceback), 128 + n a signal
(130: Ctrl-C), even one that a library swallowed on the way.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .core.errors import CrossvalError, OutsideAnalyticModel, UsageError
from .core.parallel import default_jobs
from .cli_parser import build_parser
from .cli_texts import closing as _closing, headline_block as _headline_block
from .cli_texts import parameters_line as _parameters_line, table as _table
from .systems import get_system
from .systems import names as names_all


class _Progress:
    """A tqdm progress bar on stderr when it is a terminal (and not --quiet).

    Without tqdm's monitor thread: the pools fork this process, which should then run
    no other thread (a one-system report draws its figures on forked processes only
    when it has none, :mod:`crossval.core.drawing`).
    """

    def __init__(self, quiet: bool):
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar = None

    def start(self, total: int | None, desc: str) -> None:
        if self.enabled:
            from tqdm import tqdm
            tqdm.monitor_interval = 0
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


def _check_out(out: Path) -> None:
    """The cheap checks of an output folder, before any model is loaded (the full ones follow)."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"{out}: exists and is not a folder")
    parent = next((p for p in out.absolute().parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise UsageError(f"{out}: {parent} is not a folder")


def _status(records) -> int:
    """3 if a premise is left, else 1 if a case fails, else 0."""
    if any(r.verdict == "outside" for r in records):
        return 3
    return 1 if any(not r.passed for r in records) else 0


def _load_system_files(argv: list[str]) -> list[str]:
    """Import the files named by ``--systems FILE.py`` (before the parser lists the systems)."""
    from .systems import load_file
    rest, i = [], 0
    while i < len(argv):
        if argv[i] == "--systems" and i + 1 < len(argv):
            load_file(argv[i + 1])
            i += 2
            continue
        if argv[i].startswith("--systems="):
            load_file(argv[i].split("=", 1)[1])
        else:
            rest.append(argv[i])
        i += 1
    return rest


def main(argv: list[str] | None = None) -> int:
    """The command line; returns the exit status (see the module docstring).

    SIGINT, SIGTERM and SIGHUP are recorded by :mod:`crossval.core.interrupts` while it
    runs: an interrupt that something swallowed still ends the run with 128 + its number.
    """
    from .core import interrupts

    import os

    from .core.budget import STEPS_VAR, TIMEOUT_VAR
    from .core.mjcf import ALLOW_OUTSIDE

    argv = list(sys.argv[1:] if argv is None else argv)
    mark = interrupts.begin()
    saved = interrupts.install()
    options = {v: os.environ.get(v) for v in (ALLOW_OUTSIDE, STEPS_VAR, TIMEOUT_VAR)}
    try:
        status = _main(argv, mark)
        signum = interrupts.pending()
    finally:
        if interrupts.pending() is not None:     # no worker left to hold the exit
            interrupts.stop_children()
        interrupts.restore(saved)
        interrupts.end(mark)
        for var, value in options.items():      # options passed to workers: not left behind
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value
    if signum is not None and status != 128 + signum:    # an interrupt something swallowed
        print("crossval: interrupted (outputs are committed whole before an interrupt, or not at "
              "all)", file=sys.stderr)
        return 128 + signum
    return status


def _main(argv: list[str], mark) -> int:
    from .core import interrupts

    progress = _Progress(True)
    try:
        argv = _load_system_files(argv)
        args = build_parser().parse_args(argv)
        progress = _Progress(getattr(args, "quiet", True))
        if getattr(args, "allow_outside_files", False):
            import os
            from .core.mjcf import ALLOW_OUTSIDE
            os.environ[ALLOW_OUTSIDE] = "1"
        if hasattr(args, "max_steps"):
            from .core.budget import set_from_options
            set_from_options(args.max_steps, args.side_timeout)
        if args.command != "models":            # the cache is checked before any work
            from analytic.held.store import cache_dir
            cache_dir()
        if args.command == "report":
            return _report(args, progress)
        if args.command == "sweep":
            return _sweep(args, progress)
        if args.command == "models":
            return _models()
        if args.command == "animate":
            return _animate(args, progress)
        if args.command == "cache":
            from . import cache_command
            return cache_command.run(args)
        if args.command == "equations":
            from .cli_equations import equations
            return equations(args, progress)
        if args.command == "new":
            from .cli_equations import new
            return new(args)
        return _run(args, progress)
    except OutsideAnalyticModel as exc:
        progress.close()
        print(f"crossval: outside the analytic model: {exc}", file=sys.stderr)
        return 3
    except BrokenPipeError:          # the reader went away (crossval models | head): not a bug
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        progress.close()
        written = interrupts.committed_since(mark)     # an interrupt during a commit acts after it
        print(f"crossval: interrupted after {written[-1]} was written whole" if written else
              "crossval: interrupted; nothing was written", file=sys.stderr)
        return 130
    except CrossvalError as exc:
        progress.close()
        return _error(exc, "--debug" in argv)
    except Exception as exc:
        progress.close()
        from analytic.held.private import CacheFolderError
        if isinstance(exc, CacheFolderError):         # the cache folder: the user's to fix
            print(f"crossval: error: {exc}", file=sys.stderr)
            return 2
        if _environment(exc):                         # a full disk, an I/O error, no memory
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            what = getattr(exc, "strerror", None) or "out of memory"
            print(f"crossval: error: {where}{what} (an error of the system crossval runs on)",
                  file=sys.stderr)
            return 2
        from .core.usercode import as_user_error
        user = as_user_error(exc)
        if user is not None:                          # raised in the user's own code
            return _error(user, "--debug" in argv)
        import traceback
        worker = getattr(exc, "crossval_traceback", None)     # a worker's frames, if it ran there
        print(worker, file=sys.stderr, end="") if worker else traceback.print_exc()
        print("crossval: internal error (exit 4): the traceback above is a bug", file=sys.stderr)
        return 4
    finally:
        progress.close()


def _error(exc: BaseException, debug: bool) -> int:
    """A user's error: one line (and, for an error in the user's code with ``--debug``, its
    traceback first); exit status 2."""
    details = getattr(exc, "details", "")
    if debug and details:
        print(details, file=sys.stderr, end="")
    print(f"crossval: error: {exc}", file=sys.stderr)
    return 2


def _environment(exc: BaseException) -> bool:
    """An error of the machine, not of crossval: memory, or an OSError such as a full disk, an
    I/O error or a permission a check could not foresee (a missing file is a bug: the input
    checks name those)."""
    import errno
    return isinstance(exc, MemoryError) or (isinstance(exc, OSError) and exc.errno in {
        errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EROFS, errno.EACCES, errno.EPERM,
        errno.ENOMEM, errno.EMFILE, errno.ENFILE, errno.EFBIG, errno.ENAMETOOLONG})


def _user_input(system, path: Path, scenario: str | None):
    """The ``law=`` hook for ``--input``: the file read and checked before any simulation."""
    from .core.inputs import UserInput

    if scenario is None:
        raise UsageError(f"--input {path}: name the scenario whose duration and hold period it "
                         "replaces (--scenario)")
    return UserInput.read(path, system.actuator_channels)


def _jobs(args) -> int:
    """``--jobs``, all cores when not given; fewer than one is refused."""
    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        raise UsageError(f"--jobs must be at least 1, not {jobs}")
    return jobs


def _run(args, progress) -> int:
    from .core.harness import run

    system = get_system(args.system)
    jobs = _jobs(args)
    law = _user_input(system, args.input, args.scenario) if args.input else None
    if args.json:
        from .core.atomic import check_writable_file
        check_writable_file(args.json)
    result = run(system, [args.model] if args.model else None,
                 [args.scenario] if args.scenario else None, jobs=jobs,
                 quick=args.quick, law=law, progress=progress, studies=args.study)
    records = result.records
    progress.close()
    if args.model:
        print(_parameters_line(system, args.model, result.params))
    block = _headline_block(system, result)
    if block:
        print(block)
    if not args.brief:
        print(_table(records))
    if args.json:
        from .core.atomic import atomic_write_text
        atomic_write_text(args.json, json.dumps({"cases": [r.to_json() for r in records]}, indent=1))
    outside = [r for r in records if r.verdict == "outside"]
    print(_closing(records))
    for r in outside:
        print(f"crossval: outside the analytic model: {r.scenario}: {r.candidate} "
              f"{r.metric} = {r.value:.3e} (premise: {r.note})", file=sys.stderr)
    return _status(records)


def _report(args, progress) -> int:
    from .report import build, write

    from .core.outputs import OutputFolder

    names = list(dict.fromkeys(args.system or names_all()))
    jobs = _jobs(args)
    _check_out(args.out)
    log = None if args.quiet else (lambda m: print(m, file=sys.stderr))
    with OutputFolder(args.out, tool="crossval report", force=args.force) as out:
        from .cli_equations import equation_states
        report = build(names, out.staging, jobs=jobs, equation_states=equation_states(args),
                       variants=not args.system and not args.no_variants, progress=progress,
                       log=log, animations=args.animations)
        data = write(report, out.staging)
        out.commit()
    progress.close()
    cases = data["cases"]
    failed = [c for c in cases if c["verdict"] == "fail"]
    outside = [c for c in cases if c["verdict"] == "outside" and not c.get("expected")]
    print(f"wrote {args.out}/report.md, index.html, summary.json: {_closing(cases)} "
          f"({data['wall_s']:.1f} s)")
    for c in failed + outside:
        print(f"  {c['verdict'].upper()} {c['system']}/{c['scenario']}: {c['candidate']} vs "
              f"{c['reference']} {c['metric']} = {c['value']:.3e} (tolerance {c['tolerance']})"
              + (f" [{c['model']}]" if c.get("model") else ""))
    for h in data["headlines"]:
        if h["met"] is False:
            unit = " (a ratio)" if h["unit"] == "1" else f" {h['unit']}"
            print(f"  headline misses its anchor: {h['system']}/{h['scenario']}: {h['quantity']} = "
                  f"{h['value']:.3g}{unit}, margin {h['margin']:.3g} against {h['anchor']}")
    return 3 if outside else 1 if failed else 0


def _animate(args, progress) -> int:
    import os
    os.environ.setdefault("MUJOCO_GL", "egl")
    from .animation import animate

    try:
        width, height = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        raise UsageError(f"--size {args.size!r}: expected WIDTHxHEIGHT, e.g. 480x360") from None
    from .core.animate import MIN_HEIGHT, MIN_WIDTH
    if width < MIN_WIDTH or height < MIN_HEIGHT:
        raise UsageError(f"--size {args.size}: below the smallest usable frame, {MIN_WIDTH}x{MIN_HEIGHT} "
                         "(the view, its text and the difference strip need the room)")
    if args.fps <= 0 or (args.max_frames is not None and args.max_frames < 1):
        raise UsageError("--fps and --max-frames must be positive")
    system = get_system(args.system)
    info, sim_s = animate(system, args.scenario, args.out, args.model, fps=args.fps, width=width,
                          height=height, max_frames=args.max_frames, progress=progress)
    progress.close()
    print(f"wrote {args.out}: {info.n_frames} frames, {info.render_seconds_per_frame:.3f} s/frame render, "
          f"{info.file_size_bytes / 1e3:.0f} kB (simulation {sim_s:.1f} s)")
    return 0


def _models() -> int:
    from .core.resources import models_dir
    from .variants import declared

    for name in names_all():
        system = get_system(name)
        for path in system.model_paths():
            print(f"{name:16s} {path}")
    import shutil
    import textwrap
    width = max(60, shutil.get_terminal_size((100, 24)).columns)
    for path in sorted((models_dir() / "variants").glob("*.xml")):
        print(f"{'variant':16s} {path}")
        print(textwrap.fill(declared(path), width, initial_indent=" " * 17, subsequent_indent=" " * 17))
    return 0


def _sweep(args, progress) -> int:
    from .core.harness import select
    from .sweep import MAX_VARIANTS, check_axes, exit_status, parse_set, run_sweep

    system = get_system(args.system)
    axes = [parse_set(s) for s in args.sets]
    if args.max_variants is not None and args.max_variants < 1:
        raise UsageError(f"--max-variants must be at least 1, not {args.max_variants}")
    n = check_axes(axes, args.max_variants or MAX_VARIANTS)
    jobs = _jobs(args)
    if args.out is None:
        args.out = Path("sweep")
        print(f"crossval sweep: no --out given: writing into {args.out.absolute()}", file=sys.stderr)
    _check_out(args.out)
    base = args.model or system.model_paths()[0]
    params = system.load(base)
    scenario = select(system, params, [args.scenario] if args.scenario else None, True)[0].name
    progress.start(n, f"sweep {args.system}")
    t0 = time.perf_counter()
    rows = run_sweep(system, base, axes, scenario, args.out, jobs=jobs, scheduler=args.scheduler,
                     progress=progress, force=args.force,
                     max_variants=args.max_variants or MAX_VARIANTS)
    progress.close()
    bad = [r for r in rows if r["status"] != "ok"]
    print(f"wrote {args.out}/sweep.csv, sweep.json, plots/, variants/: {len(rows) - len(bad)} of "
          f"{len(rows)} variants pass ({time.perf_counter() - t0:.1f} s)")
    for r in bad[:10]:
        print(f"  {r['status'].upper()} {r['variant']}: "
              + ", ".join(f"{a.name}={r[a.name]:g}" for a in axes)
              + (f": {r['error']}" if r["error"] else ""), file=sys.stderr)
    return exit_status(rows)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
