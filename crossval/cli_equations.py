"""``crossval equations`` and ``crossval new``: the commands of the equation-level check and of
a user's skeleton robot (the parser is :mod:`crossval.cli_parser`)."""
from __future__ import annotations

import json
from pathlib import Path

from .core.errors import UsageError
from .systems import get_system


def equation_states(args) -> int:
    """``report --equation-states``, else ``$CROSSVAL_EQUATION_STATES``, else 1000; at least 1."""
    import os
    value = args.equation_states
    if value is None:
        text = os.environ.get("CROSSVAL_EQUATION_STATES", "1000")
        try:
            value = int(text)
        except ValueError:
            raise UsageError(f"CROSSVAL_EQUATION_STATES={text!r}: not a whole number") from None
    if value < 1:
        raise UsageError(f"--equation-states must be at least 1, not {value}")
    return value


def equations(args, progress) -> int:
    from .core.equations import check_equations
    from .core.equations.render import closing, table
    from .core.harness import load

    if args.states < 1 or args.along < 0:
        raise UsageError("--states must be at least 1 and --along at least 0")
    system = get_system(args.system)
    from .cli import _jobs
    jobs = _jobs(args)
    if args.json:
        from .core.atomic import check_writable_file
        check_writable_file(args.json)
    paths, params = load(system, args.model)
    report = check_equations(system, params, paths, states=args.states, along=args.along,
                             seed=args.seed, jobs=jobs, progress=progress)
    progress.close()
    if report is None:
        raise UsageError(f"system {system.name} has no equation-level check (its analytic "
                         "model gives no equations of motion with a state map into MuJoCo)")
    print(table(report, quiet=args.quiet))
    print(closing(report))
    if args.json:
        from .core.atomic import atomic_write_text
        atomic_write_text(args.json, json.dumps(report.to_json(), indent=1))
    return 0 if report.passed else 1


def new(args) -> int:
    """Write the skeleton of a user's robot (:mod:`crossval.new_robot`)."""
    from .new_robot import new as write
    out = args.out if args.out is not None else Path(args.name)
    written = write(args.name, out)
    print(f"wrote {len(written)} files into {out}: " + ", ".join(p.name for p in written))
    print(f"next: cd {out} && crossval --systems {args.name}_system.py run {args.name}")
    return 0
