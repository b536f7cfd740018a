"""Butterfly-robot performance, measured in one run (the machine is shared: read ratios).

    python benchmarks/bench_butterfly.py [--skip-report]

Prints JSON: model-1 and model-2 right-hand-side evaluations per second, one
RK4 period (2 steps) of each per second, MuJoCo steps per second of the bundled
MJCF (with the ball rolling on the plates), the symbolic derivation time, and
the wall time of the butterfly part of ``crossval report`` (target < 20 s) and of one
quick-mode run per scenario of the shipped variant(s) (``run(..., quick=True)``, target <= 10 s).
"""
from __future__ import annotations

import json
import time

import mujoco
import numpy as np

from analytic.butterfly import excess, reduced
from analytic.butterfly.params import Params
from crossval.mjcf import load_model
from crossval.systems import butterfly

from _timing import parser, rate, report_seconds  # noqa: E402  (benchmarks/ is on sys.path when run as a script)



def main() -> dict:
    ap = parser(__doc__)
    args = ap.parse_args()
    out: dict = {}
    t0 = time.perf_counter()
    reduced.compiled("centre")
    excess.compiled()
    out["derive_and_lambdify_s"] = time.perf_counter() - t0
    path = butterfly.DEFAULT_MODEL
    m = load_model(path)
    p = Params.from_model(m, path)
    f1 = reduced.make_rhs(p)
    f2 = excess.make_rhs(p)
    x1 = np.array([0.1, 0.2, 0.3, -0.4])
    x2 = excess.consistent_state(p, *x1)

    def loop(n, f, x):
        for _ in range(n):
            f(0.0, x, 0.01)
    out["model1_rhs_evals_per_s"] = rate(lambda n: loop(n, f1, x1), 20_000)
    out["model2_rhs_evals_per_s"] = rate(lambda n: loop(n, f2, x2), 5_000)
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=100)
    out["mujoco_steps_per_s"] = rate(lambda n: mujoco.mj_step(m, d, nstep=n), 5_000)
    out["mujoco_geoms"] = int(m.ngeom)
    if not args.skip_report:
        out["report_wall_s"] = report_seconds(butterfly)
        variants = sorted(butterfly.DEFAULT_MODEL.parent.glob("variants/butterfly_*.xml"))
        for v in variants[:1]:
            for s in butterfly.SCENARIOS:
                t0 = time.perf_counter()
                butterfly.run(v, s, quick=True)
                out[f"quick_{v.stem}_{s}_wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
