"""Sphericle performance, measured in one run (the machine is shared: read ratios).

    python benchmarks/bench_sphericle.py [--skip-report]

Prints JSON: symbolic derivation + lambdify time (route A, route B), analytic
right-hand-side evaluations per second (route A, generated code), held-input
periods per second (one DOP853 restart each), MuJoCo steps per second of the
bundled MJCF while driving, and the wall time of the sphericle part of
``crossval report`` (target < 20 s).
"""
from __future__ import annotations

import json
import time

import mujoco
import numpy as np

from analytic.sphericle import derivation, dynamics
from analytic.sphericle.params import Params
from analytic.sphericle.rotations import cart_rotation, mat_to_quat
from crossval.mjcf import load_model
from crossval.systems import sphericle

import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from _timing import parser  # noqa: E402  (benchmarks/ is on sys.path when run as a script)


def main() -> dict:
    ap = parser(__doc__)
    args = ap.parse_args()
    out: dict = {}
    t0 = time.perf_counter()
    derivation.kane_functions()
    out["derive_route_A_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    derivation.lagrange_functions()
    out["derive_route_B_s"] = time.perf_counter() - t0

    path = sphericle.DEFAULT_MODEL
    model = load_model(path)
    params = Params.from_model(model, path)
    rhs = dynamics.make_rhs(params)
    s = dynamics.rest_state()
    s[6:10] = mat_to_quat(cart_rotation(0.2, -0.1, 0.4))
    s[10:14] = [0.3, 0.5, -1.0, 0.4]
    u = np.array([0.5, 1e-3])
    n = 5000
    t0 = time.perf_counter()
    for _ in range(n):
        rhs(0.0, s, u)
    out["rhs_evals_per_s"] = n / (time.perf_counter() - t0)

    inputs = sphericle.SIGNALS["turning"].held()[:200]
    t0 = time.perf_counter()
    tr = dynamics.simulate_zoh(params, s, inputs, sphericle.PERIOD)
    wall = time.perf_counter() - t0
    out["held_periods_per_s"] = len(inputs) / wall
    out["rhs_evals_per_period"] = tr.metadata["nfev"] / len(inputs)

    data = mujoco.MjData(model)
    data.ctrl[model.actuator("drive_forward").id] = 0.5
    data.ctrl[model.actuator("drive_turn").id] = 1e-3
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, data)
    out["mujoco_steps_per_s"] = n / (time.perf_counter() - t0)
    out["mujoco_timestep_s"] = model.opt.timestep

    if not args.skip_report:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            sec = sphericle.report(Path(tmp))
            out["report_wall_s"] = time.perf_counter() - t0
            out["report_cases"] = len(sec.cases)
            out["report_failed"] = sum(not c.passed for c in sec.cases)
    print(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
