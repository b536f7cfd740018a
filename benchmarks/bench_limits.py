"""The floor of issue 12's three commands: start-up plus raw MuJoCo stepping of their steps.

    python benchmarks/bench_limits.py [--jobs 2]

No command can be faster than the interpreter importing what every run needs
(mujoco, numpy, numba) plus MuJoCo stepping the same number of steps of the
same models, spread over ``jobs`` cores. This script runs, in-process, what
each command simulates, sums the raw ``mj_step`` time of every MuJoCo side's
steps (each stepped in one call from its model's initial state, as
``bench_overhead.py`` does), and prints the floor ``start-up + raw / jobs`` for

* the sweep ``sweep shell_pendulum --set pendulum.mass=1:3:8`` (its 8 variants, quick);
* ``report --system shell_pendulum`` (all scenarios; the convergence study's own
  steps are not counted, so this floor is lower than the true one);
* the whole ``report`` (the three systems and the shipped variants; studies not counted).

One run, noisy machine: read the floors as lower bounds of the right size.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco

from crossval.core.harness import run
from crossval.core.mjcf import load_model
from crossval.systems import get_system

HERE = Path(__file__).resolve().parent


def startup_s() -> float:
    """Seconds for a fresh interpreter to import mujoco, numpy and numba (best of three)."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import mujoco, numpy, numba"], check=True)
        best = min(best, time.perf_counter() - t0)
    return best


def raw_seconds(result) -> tuple[float, int]:
    """(seconds, steps) of plain ``mj_step`` for every MuJoCo side of a :class:`RunResult`."""
    raw, steps = 0.0, 0
    for res in result.scenarios.values():
        for traj in res.runs.values():
            dt = traj.meta.get("timestep")
            n = int(traj.meta.get("steps") or (round(traj.time[-1] / dt) if dt else 0))
            if not n:
                continue
            path = traj.meta.get("model")
            if path is None or result.system.name == "shell_pendulum":
                path = next(p for p in result.mjcfs if ("contact" in Path(p).name) ==
                            (traj.meta.get("kind") == "contact"))
            model = load_model(path)
            data = mujoco.MjData(model)
            t0 = time.perf_counter()
            mujoco.mj_step(model, data, nstep=n)
            raw += time.perf_counter() - t0
            steps += n
    return raw, steps


def sweep_raw() -> tuple[float, int]:
    from crossval.sweep import parse_set, run_sweep
    system = get_system("shell_pendulum")
    raw, steps = 0.0, 0
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(system, system.model_paths()[0], [parse_set("pendulum.mass=1:3:8")], "open_loop",
                  Path(tmp) / "s", jobs=1)
        for f in sorted((Path(tmp) / "s" / "variants").glob("*.xml")):
            r, n = raw_seconds(run(system, [f], ["open_loop"], quick=True, checks=False))
            raw, steps = raw + r, steps + n
    return raw, steps


def report_raw(names, variants: bool) -> tuple[float, int]:
    raw, steps = 0.0, 0
    for name in names:
        r, n = raw_seconds(run(get_system(name), checks=False))
        raw, steps = raw + r, steps + n
    if variants:
        from crossval.variants import Outside, variant_plans
        for f, plan in variant_plans():
            if not isinstance(plan, Outside):
                r, n = raw_seconds(run(plan.system, [f], quick=True, checks=False))
                raw, steps = raw + r, steps + n
    return raw, steps


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    start = startup_s()
    out = {"startup_s": start, "jobs": args.jobs}
    for key, measure in (("sweep_s", sweep_raw),
                         ("report_shell_pendulum_s", lambda: report_raw(["shell_pendulum"], False)),
                         ("report_all_s", lambda: report_raw(["shell_pendulum", "sphericle", "butterfly"],
                                                             True))):
        raw, steps = measure()
        out[key] = {"raw_mujoco_s": raw, "mujoco_steps": steps, "floor_s": start + raw / args.jobs}
    print(f"{'command':26s} {'MuJoCo steps':>13s} {'raw s':>7s} {'floor s':>8s}   (start-up {start:.2f} s)")
    for key in ("sweep_s", "report_shell_pendulum_s", "report_all_s"):
        r = out[key]
        print(f"{key:26s} {r['mujoco_steps']:13d} {r['raw_mujoco_s']:7.2f} {r['floor_s']:8.2f}")
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
