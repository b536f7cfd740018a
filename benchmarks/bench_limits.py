"""The floor of issue 12's commands: start-up, MuJoCo's own stepping, and the libraries they need.

    python benchmarks/bench_limits.py [--jobs 2] [--only KEY]

Each command (the sweep ``sweep shell_pendulum --set pendulum.mass=1:3:8``,
``report --system shell_pendulum``, the whole ``report``) runs once here,
in-process and on one job, with a clock around every call into MuJoCo's
stepping (``mujoco.mj_step`` and ``mujoco.rollout.Rollout.rollout``). The clock
counts process CPU time, so threads a rollout may start are counted too, and it
subtracts its own cost per call (calibrated on an empty call). What the clock
measures is the stepping of exactly the steps the command takes, from the
states it takes them in, studies and checks included.

Three floors follow, each a lower bound for ``jobs`` cores used perfectly:

``floor_mujoco_s``
    interpreter start-up (``import mujoco, numpy`` in a fresh process) plus the
    MuJoCo CPU time over ``jobs``;
``floor_required_s``
    that plus, over ``jobs``, what loading the libraries the command cannot do
    without costs in a fresh process: numba with one compiled right-hand side
    from the cache (the compiled analytic side), and matplotlib's figure and
    Agg canvas (the figures). Dividing these by ``jobs`` too is generous: one
    process loads a library, it cannot be split over the cores;
``ideal_split_s``
    start-up plus the command's one-job wall time (below) over ``jobs``: this
    code's whole work spread over the cores with nothing serial, a bound for
    this implementation (the floors above bound any);
``rest_cpu_s``
    the command's wall time on one job, in a fresh process that has imported
    only mujoco and numpy, minus the MuJoCo time: all the other work it does
    (imports, analytic integration, judging, figures, writing), for a picture
    of how much there is to spread over the cores.

One run, noisy machine: read the floors as lower bounds of the right size.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _timing import SteppingClock

COMMANDS = {
    "sweep_s": ["sweep", "shell_pendulum", "--set", "pendulum.mass=1:3:8"],
    "report_shell_pendulum_s": ["report", "--system", "shell_pendulum"],
    "report_all_s": ["report"],
}

#: fresh-interpreter snippets: bare start-up, and the libraries on top of it
BARE = "import mujoco, numpy"
LIBRARIES = {
    "numba_s": BARE + "; from analytic.shell_pendulum.compiled import compiled_rhs; compiled_rhs('C')",
    "matplotlib_s": BARE + "; from matplotlib.figure import Figure; "
                           "from matplotlib.backends.backend_agg import FigureCanvasAgg",
}


def fresh_s(code: str, repeat: int = 3) -> float:
    """Best wall time [s] of ``python -c code`` in a fresh interpreter."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def measure(argv: list[str]) -> dict:
    """Run ``crossval argv --jobs 1`` in this process with the clock on; its MuJoCo time and wall."""
    from crossval.cli import main
    with tempfile.TemporaryDirectory() as tmp, SteppingClock() as clock, \
            contextlib.redirect_stdout(io.StringIO()):
        t0 = time.perf_counter()
        code = main(argv + ["--jobs", "1", "--quiet", "--out", str(Path(tmp) / "out")])
        wall = time.perf_counter() - t0
    if code not in (0, 1):
        raise SystemExit(f"crossval {' '.join(argv)} exited with {code}")
    return {"mujoco_cpu_s": clock.mujoco_s, "stepping_calls": clock.calls, "one_job_wall_s": wall}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2, help="cores the floors assume (default 2)")
    ap.add_argument("--only", choices=sorted(COMMANDS), help="measure this command alone")
    ap.add_argument("--measure", choices=sorted(COMMANDS), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:                       # the child of one command's measurement
        print(json.dumps(measure(COMMANDS[args.measure])))
        return {}
    start = fresh_s(BARE)
    libs = {k: max(0.0, fresh_s(code) - start) for k, code in LIBRARIES.items()}
    out = {"startup_s": start, "jobs": args.jobs, **libs}
    for key, argv in COMMANDS.items():
        if args.only not in (None, key):
            continue
        # each command in a fresh interpreter, so that its imports count in its rest
        done = subprocess.run([sys.executable, __file__, "--measure", key], check=True,
                              capture_output=True, text=True)
        r = json.loads(done.stdout.strip().splitlines()[-1])
        r["floor_mujoco_s"] = start + r["mujoco_cpu_s"] / args.jobs
        r["floor_required_s"] = start + (r["mujoco_cpu_s"] + sum(libs.values())) / args.jobs
        r["ideal_split_s"] = start + r["one_job_wall_s"] / args.jobs
        r["rest_cpu_s"] = max(0.0, r["one_job_wall_s"] - r["mujoco_cpu_s"])
        out[key] = r
    print(f"start-up {start:.2f} s; numba with one compiled rhs +{libs['numba_s']:.2f} s; "
          f"matplotlib figure + Agg +{libs['matplotlib_s']:.2f} s; floors on {args.jobs} cores")
    print(f"{'command':26s} {'MuJoCo CPU s':>12s} {'other CPU s':>11s} {'floor s':>8s} "
          f"{'with libraries s':>16s} {'ideal split s':>13s}")
    for key in (k for k in COMMANDS if k in out):
        r = out[key]
        print(f"{key:26s} {r['mujoco_cpu_s']:12.2f} {r['rest_cpu_s']:11.2f} "
              f"{r['floor_mujoco_s']:8.2f} {r['floor_required_s']:16.2f} {r['ideal_split_s']:13.2f}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
