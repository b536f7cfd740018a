"""Shell-pendulum performance, measured in one run (this machine is noisy: read ratios).

    python benchmarks/bench_shell_pendulum.py [--skip-report]

Prints: analytic right-hand-side evaluations per second (generated code, per
formulation), held-input segments per second (one scipy restart each),
MuJoCo steps per second for each bundled model, and the wall time of the
whole shell-pendulum part of ``crossval report`` (target: under 10 s on the
2-core machine).
"""
from __future__ import annotations

import json
import time

import mujoco
import numpy as np

from analytic.shell_pendulum.formulations import FORMULATIONS
from analytic.shell_pendulum.numeric import numeric_model, state_derivative_function
from analytic.shell_pendulum.simulate import TIGHT, simulate
from crossval.signals import OpenLoop, RaisedCosinePulse
from crossval.systems import shell_pendulum
from crossval.systems.shell_pendulum.mujoco_side import ShellPendulumSim

from _timing import parser, rate, report_seconds  # noqa: E402  (benchmarks/ is on sys.path when run as a script)



def main() -> dict:
    ap = parser(__doc__)
    args = ap.parse_args()
    path = shell_pendulum.DEFAULT_MODEL
    sim = ShellPendulumSim(mujoco.MjModel.from_xml_path(str(path)), path)
    out: dict = {"rhs_evals_per_s": {}, "mujoco_steps_per_s": {}}
    x = np.array([0.1, 0.2, 0.3, 0.4])
    P = sim.params.as_tuple()
    for name in FORMULATIONS:
        # the generated function scipy calls during integration, with the same arguments
        f = state_derivative_function(name)
        k1, k2 = numeric_model(name, sim.params).torque_map()

        def loop(n, f=f, k1=k1, k2=k2):
            for _ in range(n):
                f(0.0, x, 0.5, k1, k2, *P)
        out["rhs_evals_per_s"][name] = rate(loop, 50_000)
    law = OpenLoop(RaisedCosinePulse(), 1e-3)
    t0 = time.perf_counter()
    simulate(numeric_model("C", sim.params), law, 10.0, TIGHT)
    out["analytic_held_segments_per_s"] = 10_000 / (time.perf_counter() - t0)
    for p in (shell_pendulum.DEFAULT_MODEL, shell_pendulum.CONTACT_MODEL):
        m = mujoco.MjModel.from_xml_path(str(p))
        d = mujoco.MjData(m)
        out["mujoco_steps_per_s"][p.name] = rate(lambda n: mujoco.mj_step(m, d, nstep=n), 20_000)
    if not args.skip_report:
        out["shell_pendulum_report_s"] = report_seconds(shell_pendulum)
    print(json.dumps(out, indent=1))
    return out


if __name__ == "__main__":
    main()
