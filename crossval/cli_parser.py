"""The ``crossval`` argument parser: every subcommand, its options and its help.

The commands themselves are in :mod:`crossval.cli`; ``crossval --help`` ends with
:data:`EPILOG`, worked examples.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .systems import names

EPILOG = """\
your own robot (see the README, "Validate your own model"):
  crossval new my_robot --out my_robot              a runnable skeleton to start from
  crossval --systems my_robot_system.py run my_robot
  crossval --systems my_robot_system.py report --out report

examples:
  crossval models                                   list the bundled MJCF files
  crossval report --out report                      all bundled systems
  crossval report --out report --system shell_pendulum
  crossval run shell_pendulum --scenario open_loop --model my_variant.xml --json cases.json
  crossval run shell_pendulum --scenario open_loop --input my_torque.csv
  crossval equations shell_pendulum                 which term of which model differs, if any
  crossval sweep shell_pendulum --set pendulum.mass=1:4:7 --out sweep_mass --jobs 2
  crossval sweep shell_pendulum --set shell.radius=0.2:0.3:3 --set pendulum.ipos[2]=-0.05:-0.1:3
  crossval cache --prune 30                         drop derivations no run used for 30 days

An MJCF variant is run with its own parameters: the analytic models read masses,
inertias, radius, pendulum offset and damping from the file. A file the analytic
model cannot represent is an error that says why, never a pass.
"""



def _shared(parser, *, force: bool = False, outside: bool = False, budgets: bool = True) -> None:
    """The options several subcommands share, said once."""
    if budgets:
        from .core.budget import MAX_STEPS, SIDE_TIMEOUT
        parser.add_argument("--max-steps", type=int, default=None, metavar="N",
                            help=f"run a simulation of more than {MAX_STEPS:,} MuJoCo steps (or "
                                 "hold periods): the default budget, which refuses a timestep "
                                 "too fine to be meant before anything runs")
        parser.add_argument("--side-timeout", type=float, default=None, metavar="S",
                            help=f"stop a simulation (your own functions in it included) still "
                                 f"running after S seconds (default {SIDE_TIMEOUT:g})")
    if force:
        parser.add_argument("--force", action="store_true",
                            help="write into a folder that also holds files crossval did not "
                                 "write (they are kept untouched; only crossval's own files are "
                                 "replaced)")
    if outside:
        parser.add_argument("--allow-outside-files", action="store_true",
                            help="let the MJCF's includes and assets resolve outside its own folder")
    parser.add_argument("--quiet", action="store_true", help="no progress line")


def scenario_listing() -> str:
    """Every registered system's scenarios with their descriptions (read from its bundled model)."""
    import textwrap

    from .core.errors import CrossvalError
    from .systems import get_system
    out = ["systems and their scenarios (crossval run SYSTEM --scenario NAME):"]
    for name in names():
        system = get_system(name)
        try:
            scenarios = system.scenarios(system.load(system.model_paths()[0]))
        except (CrossvalError, OSError) as exc:
            out.append(f"  {name}: its scenarios could not be listed ({exc})")
            continue
        out.append(f"  {name}:")
        for sc in scenarios.values():
            text = f"{sc.name} ({sc.t_final:g} s): {sc.description}"
            out.append(textwrap.fill(text, 96, initial_indent="    ", subsequent_indent="      "))
    return "\n".join(out) + "\n"


def _with_scenarios(parser: argparse.ArgumentParser) -> None:
    """``--help`` of ``parser`` ends with :func:`scenario_listing`, built only when asked for."""
    base = parser.format_help
    parser.format_help = lambda: base() + "\n" + scenario_listing()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="crossval",
        description="Cross-validate analytic Euler-Lagrange models of rolling robots against "
                    "their MuJoCo twins, under identical (zero-order-hold) inputs.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--systems", metavar="FILE.py", action="append",
                   help="import your own system from FILE.py first (repeatable; before the command): "
                        "it registers with crossval.systems.register and is then named like the "
                        "bundled ones")
    p.add_argument("--debug", action="store_true",
                   help="an error in your own code (a --systems file, its to_mujoco, observers, "
                        "premises...) prints its full traceback, not only the line naming it")
    _with_scenarios(p)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("report", help="write summary.json, report.md, index.html and figures",
                       description="Run every scenario of the bundled models and write the "
                                   "agreement report into DIR.")
    r.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    r.add_argument("--system", choices=names(), action="append",
                   help="only this system (repeatable; default: all)")
    r.add_argument("--jobs", type=int, default=None, help="processes (default: all cores)")
    r.add_argument("--no-variants", action="store_true",
                   help="skip the models_xml/variants section (it is skipped with --system too)")
    r.add_argument("--animations", action="store_true",
                   help="embed one short clip per system (the twin with its analytic ghost)")
    r.add_argument("--equation-states", type=int, default=None, metavar="N",
                   help="random states per model of the equation-level check (default 1000, "
                        "or $CROSSVAL_EQUATION_STATES)")
    _shared(r, force=True)
    _run_parser(sub)
    _equations_parser(sub)
    _sweep_parser(sub)
    _animate_parser(sub)
    n = sub.add_parser("new", help="write a runnable skeleton of your own robot to start from",
                       description="Write the skeleton of a robot of your own into DIR: a sympy "
                                   "model (Kane's method), its MJCF, the wiring through the public "
                                   "API, a pytest file and a README of the steps. It runs as it "
                                   "is (a motor-driven pendulum); replace the pendulum step by "
                                   "step. DIR must be new or empty.",
                       formatter_class=argparse.RawDescriptionHelpFormatter,
                       epilog="example:\n  crossval new my_robot --out my_robot\n"
                              "  cd my_robot && crossval --systems my_robot_system.py run my_robot")
    n.add_argument("name", help="the robot's name: a lower-case identifier, e.g. my_robot")
    n.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="the folder to write (default: ./NAME)")
    sub.add_parser("models", help="list the bundled MJCF files (copy one to study a variant)",
                   description="List every system's bundled MJCF files and the shipped variants, "
                               "with their paths.")
    from . import cache_command
    cache_command.add_parser(sub)
    return p


def _run_parser(sub) -> None:
    q = sub.add_parser("run", help="cross-validate one system on one MJCF file",
                       description="Run one system's scenario(s) on an MJCF file (parameters "
                                   "taken from that file), print the agreement table and exit "
                                   "non-zero when a threshold fails.")
    q.add_argument("system", choices=names())
    q.add_argument("--scenario", default=None, help="scenario name (default: all of the system)")
    q.add_argument("--model", type=Path, default=None, help="MJCF file (default: the bundled one)")
    q.add_argument("--input", type=Path, default=None, metavar="FILE.csv",
                   help="replace the scenario's input by your own: a header 'time,<actuator>,...', "
                        "each value held from its row's time to the next (times on multiples of "
                        "the scenario's hold period, none after its end; needs --scenario)")
    q.add_argument("--quick", action="store_true",
                   help="the variant/sweep mode: fewer analytic sides (e.g. one formulation), "
                        "same thresholds")
    q.add_argument("--study", action="store_true",
                   help="also run the system's long studies (the convergence in the MuJoCo "
                        "timestep) and print their records")
    q.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the case records")
    q.add_argument("--brief", action="store_true",
                   help="print the headlines and the closing counts only (no case table)")
    q.add_argument("--jobs", type=int, default=None,
                   help="processes (default: all cores; the results are the same for any number)")
    _shared(q, outside=True)
    _with_scenarios(q)


def _equations_parser(sub) -> None:
    e = sub.add_parser(
        "equations", help="check each analytic model's equations of motion against MuJoCo's, "
                          "and name the term that differs",
        description="At seeded states, put MuJoCo at each analytic model's state through the "
                    "system's state map and compare the model's equations with MuJoCo's own "
                    "(its inertia, bias, passive and actuator forces projected on the model's "
                    "admissible motions: contact and constraint forces drop out). Each "
                    "equation's residual is split into configuration, input, velocity and "
                    "inertia terms; a term that differs is named in one sentence. Exit 0 when "
                    "every correct model agrees (and every deliberately wrong one shipped with "
                    "the system has its defect named), 1 otherwise.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  crossval equations shell_pendulum\n"
               "  crossval equations sphericle --states 200 --json sphericle_equations.json\n"
               "  crossval --systems my_robot_system.py equations my_robot")
    e.add_argument("system", choices=names())
    e.add_argument("--model", type=Path, action="append", default=None, metavar="FILE",
                   help="MJCF file (repeatable: files run together; default: the bundled ones)")
    e.add_argument("--states", type=int, default=1000, metavar="N",
                   help="random states per model (default 1000)")
    e.add_argument("--along", type=int, default=50, metavar="N",
                   help="states along each scenario's reference run (default 50; 0: none)")
    e.add_argument("--seed", type=int, default=20261223, help="seed of the random states")
    e.add_argument("--json", type=Path, default=None, metavar="FILE",
                   help="write the records (the layout other tools read)")
    e.add_argument("--jobs", type=int, default=None, help="processes (default: all cores)")
    _shared(e, outside=True)


def _sweep_parser(sub) -> None:
    w = sub.add_parser("sweep", help="cross-validate a grid of parameter variants",
                       description="Build variants of a base MJCF with MjSpec, cross-validate each, "
                                   "and write sweep.csv, sweep.json, plots/ and variants/ into DIR. "
                                   "ELEMENT is a body, joint, geom or actuator name; FIELD an MjSpec "
                                   "attribute (mass, ipos[2], inertia[1], damping, size[0], ...); "
                                   "N values from START to STOP inclusive. Two --set give a grid "
                                   "(heat maps).",
                       formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG)
    w.add_argument("system", choices=names())
    w.add_argument("--set", dest="sets", action="append", required=True,
                   metavar="ELEMENT.FIELD=START:STOP:N", help="a swept parameter (repeatable)")
    w.add_argument("--scenario", default=None, help="scenario (default: the system's first)")
    w.add_argument("--model", type=Path, default=None, help="base MJCF (default: the bundled one)")
    w.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="output folder (default: ./sweep, said when the sweep starts)")
    w.add_argument("--jobs", type=int, default=None, help="local processes (default: all cores)")
    w.add_argument("--max-variants", type=int, default=None, metavar="N",
                   help="run a grid larger than 10,000 variants (the default bound)")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster (needs the [dask] extra)")
    _shared(w, force=True, outside=True)


def _animate_parser(sub) -> None:
    a = sub.add_parser("animate", help="render a run: the MuJoCo twin with the analytic model as a ghost",
                       description="Run one scenario (quick mode) and render the MuJoCo twin with "
                                   "the analytic trajectory drawn as a translucent ghost in the same "
                                   "model: same frames, same camera, a time stamp and the current "
                                   "difference on each frame. Headless (MUJOCO_GL=egl by default). "
                                   "The format follows the suffix: .mp4, .webm or .gif.")
    a.add_argument("system", choices=names())
    a.add_argument("--scenario", required=True, help="scenario name")
    a.add_argument("--out", required=True, type=Path, metavar="FILE", help=".mp4, .webm or .gif")
    a.add_argument("--model", type=Path, default=None, help="MJCF file (default: the bundled one)")
    a.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    a.add_argument("--size", default="480x360", metavar="WxH", help="frame size (default 480x360)")
    a.add_argument("--max-frames", type=int, default=None, metavar="N",
                   help="at most N frames (the clip then plays faster than real time)")
    _shared(a)
