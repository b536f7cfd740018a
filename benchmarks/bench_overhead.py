"""How far from the limit: harness time against MuJoCo's own stepping time in the same run.

    python benchmarks/bench_overhead.py [--json FILE]

For every built-in system, the quick run of every scenario on one process
(``harness.run(system, quick=True, jobs=1, checks=False)``): its wall time
against the CPU time spent inside MuJoCo's stepping calls during that run
(``mj_step`` and rollouts, clocked by :class:`_timing.SteppingClock`: the very
steps taken, from the states they were taken in). The ratio is the harness's
overhead over the limit (aim <= 1.5; it includes the analytic sides, the
observables and the judging). Also per system: the analytic and MuJoCo sides'
own times. The machine is shared and noisy: read ratios.
"""
from __future__ import annotations

import argparse
import json
import time

from _timing import SteppingClock
from crossval.core.harness import run
from crossval.systems import get_system

SYSTEMS = ("shell_pendulum", "sphericle", "butterfly")


def measure(name: str) -> dict:
    system = get_system(name)
    run(system, quick=True, jobs=1, checks=False)         # warm: code generated, caches loaded
    with SteppingClock() as clock:
        t0 = time.perf_counter()
        result = run(system, quick=True, jobs=1, checks=False)
        wall = time.perf_counter() - t0
    raw, analytic, twin, steps = clock.mujoco_s, 0.0, 0.0, 0
    for res in result.scenarios.values():
        for traj in res.runs.values():
            dt = traj.meta.get("timestep")
            n = int(traj.meta.get("steps") or (round(traj.time[-1] / dt) if dt else 0))
            if n:
                twin += traj.wall_s
                steps += n
            else:
                analytic += traj.wall_s
    return {"harness_s": wall, "mujoco_cpu_s": raw, "overhead_ratio": wall / raw if raw else None,
            "mujoco_steps": steps, "mujoco_sides_s": twin, "analytic_sides_s": analytic,
            "analytic_over_mujoco": analytic / twin if twin else None}


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", default=None, help="also write the results to this file")
    args = ap.parse_args()
    out = {name: measure(name) for name in SYSTEMS}
    print(f"{'system':16s} {'harness s':>10s} {'MuJoCo CPU s':>13s} {'overhead':>9s} "
          f"{'analytic/MuJoCo':>16s}")
    for name, r in out.items():
        ratio = "-" if r["overhead_ratio"] is None else f"{r['overhead_ratio']:.2f}"
        share = "-" if r["analytic_over_mujoco"] is None else f"{r['analytic_over_mujoco']:.2f}"
        print(f"{name:16s} {r['harness_s']:10.2f} {r['mujoco_cpu_s']:13.2f} {ratio:>9s} {share:>16s}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
