"""Today's code against main at 95221f5, side by side in one run (issue 12's targets).

    python benchmarks/compare_main.py [--base 95221f5] [--skip-tests] [--json FILE]

The base commit is unpacked into a temporary folder (``git archive``) and run
with this checkout's virtual environment (the same packages), its packages put
first on ``PYTHONPATH``. Measured, each once, on this machine (noisy: read the
ratios):

* the held-segment rate of the analytic side (shell pendulum, formulation C,
  open-loop pulse, 10 s at a 1 ms hold), target >= 10x;
* ``crossval sweep shell_pendulum --set pendulum.mass=1:3:8 --jobs 2``, target >= 5x faster;
* ``crossval report --system shell_pendulum``, target <= 0.35x the time;
* the whole ``crossval report`` (bundled systems and variants), target <= 0.5x;
* the same sweep with 40 variants (context, no target: the rate of a long sweep, where the
  start-up and the plots weigh little);
* the tests that exist at the base, by test id (setup + call + teardown from
  ``pytest --durations``), summed over the ids both suites have, target <= 0.6x.

Each command runs ``--repeat`` times (default 2), base and now alternately, and
the best of each is compared (the machine's noise is one-sided: it only slows
a run down). ``benchmarks/bench_limits.py`` then gives each command's floors in
the same run (start-up plus MuJoCo's CPU time inside the command over two cores,
and that plus loading numba and matplotlib), and each target is printed as a
wall time beside them: how far from the limit, and whether a target is below it.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable

HELD_OLD = """
import time, mujoco
from analytic.shell_pendulum.params import read_params
from analytic.shell_pendulum.numeric import numeric_model
from analytic.shell_pendulum.simulate import TIGHT, simulate
from crossval.signals import OpenLoop, RaisedCosinePulse
m = mujoco.MjModel.from_xml_path("models_xml/shell_pendulum.xml")
p, _ = read_params(m, "x")
model = numeric_model("C", p)
simulate(model, OpenLoop(RaisedCosinePulse(), 1e-3), 1.0, TIGHT)
t = time.perf_counter(); simulate(model, OpenLoop(RaisedCosinePulse(), 1e-3), 10.0, TIGHT)
print(10000 / (time.perf_counter() - t))
"""
HELD_NEW = """
import time
from crossval.systems import get_system
from analytic.shell_pendulum.numeric import numeric_model
from analytic.shell_pendulum.simulate import TIGHT, simulate
from crossval.core.signals import OpenLoop, RaisedCosinePulse
s = get_system("shell_pendulum"); p = s.load(s.model_paths()[0])
model = numeric_model("C", p)
law = lambda: OpenLoop({"motor_torque": RaisedCosinePulse(1.0, 5.0)}, 1e-3)
simulate(model, law(), 1.0, TIGHT)
t = time.perf_counter(); simulate(model, law(), 10.0, TIGHT)
print(10000 / (time.perf_counter() - t))
"""


#: the commands measured, by their keys in the result
COMMANDS = ("sweep_s", "report_shell_pendulum_s", "report_all_s", "sweep40_s")
#: each target as a wall time [s], from the base's: the sweep 5x faster, the reports 0.35x, 0.5x
TARGET_S = {"sweep_s": lambda b: b / 5, "report_shell_pendulum_s": lambda b: 0.35 * b,
            "report_all_s": lambda b: 0.5 * b, "sweep40_s": lambda b: float("nan")}
#: the commands whose floors bench_limits.py measures
FLOOR_KEYS = ("sweep_s", "report_shell_pendulum_s", "report_all_s")


def run(cmd, cwd, tree: Path | None, timeout=3600) -> tuple[float, subprocess.CompletedProcess]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    return time.perf_counter() - t0, done


def durations(text: str) -> dict[str, float]:
    """Per test id: setup + call + teardown seconds from ``pytest --durations=0`` output."""
    out: dict[str, float] = {}
    for m in re.finditer(r"^([\d.]+)s (setup|call|teardown)\s+(\S+)$", text, re.M):
        out[m.group(3)] = out.get(m.group(3), 0.0) + float(m.group(1))
    return out


def main() -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", default="95221f5")
    ap.add_argument("--skip-tests", action="store_true")
    ap.add_argument("--repeat", type=int, default=2, help="runs of each command, best kept")
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", choices=COMMANDS, default=None,
                    help="measure this command alone (and its floors; no held rate or tests)")
    args = ap.parse_args()
    res: dict = {"base": args.base}
    with tempfile.TemporaryDirectory(prefix="crossval-base-") as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = subprocess.run(["git", "archive", args.base], cwd=ROOT, capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive.stdout, check=True)
        trees = {"base": (base, base), "now": (ROOT, None)}
        cli = [PY, "-m", "crossval.cli"]

        held = {}
        for name, code in () if args.only else (("base", HELD_OLD), ("now", HELD_NEW)):
            cwd, tree = trees[name]
            _, done = run([PY, "-c", code], cwd, tree)
            held[name] = float(done.stdout.strip().splitlines()[-1])
        if held:
            res["held_segments_per_s"] = held | {"ratio": held["now"] / held["base"], "target": ">= 10"}

        for key, extra, target in (
                ("sweep_s", ["sweep", "shell_pendulum", "--set", "pendulum.mass=1:3:8", "--jobs", "2"],
                 "base/now >= 5"),
                ("report_shell_pendulum_s", ["report", "--system", "shell_pendulum"], "now/base <= 0.35"),
                ("report_all_s", ["report"], "now/base <= 0.5"),
                ("sweep40_s", ["sweep", "shell_pendulum", "--set", "pendulum.mass=1:3:40", "--jobs", "2"],
                 "base/now, context (no target): 40 variants, the steady rate of a long sweep")):
            if args.only not in (None, key):
                continue
            walls: dict[str, list[float]] = {"base": [], "now": []}
            for r in range(args.repeat):
                for name, (cwd, tree) in trees.items():
                    out = Path(tmp) / f"{key}_{name}_{r}"
                    wall, done = run(cli + extra + ["--out", str(out), "--quiet"], cwd, tree)
                    if done.returncode not in (0, 1):
                        raise SystemExit(f"{name} {key} failed: {done.stderr[-2000:]}")
                    walls[name].append(wall)
            times = {name: min(w) for name, w in walls.items()}
            res[key] = times | {"runs": walls, "now_over_base": times["now"] / times["base"],
                                "target": target, "target_s": TARGET_S[key](times["base"])}

        if not (args.skip_tests or args.only):
            per = {}
            for name, (cwd, tree) in trees.items():
                wall, done = run([PY, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                  "--durations=0", "--durations-min=0", "tests"], cwd, tree)
                per[name] = (wall, durations(done.stdout), done.stdout.strip().splitlines()[-1])
            common = sorted(set(per["base"][1]) & set(per["now"][1]))
            b = sum(per["base"][1][i] for i in common)
            n = sum(per["now"][1][i] for i in common)
            res["tests"] = {"common_ids": len(common), "base_ids": len(per["base"][1]),
                            "now_ids": len(per["now"][1]), "base_s": b, "now_s": n,
                            "now_over_base": n / b if b else None, "target": "<= 0.6",
                            "base_suite_wall_s": per["base"][0], "now_suite_wall_s": per["now"][0],
                            "base_summary": per["base"][2], "now_summary": per["now"][2]}
    if args.only in (None, *FLOOR_KEYS):
        _, done = run([PY, str(ROOT / "benchmarks" / "bench_limits.py")]
                      + (["--only", args.only] if args.only else []), ROOT, None)
        res["floors"] = json.loads(done.stdout.strip().splitlines()[-1])
    print(f"{'measure':28s} {'base':>10s} {'now':>10s} {'ratio':>8s}  target")
    if "held_segments_per_s" in res:
        h = res["held_segments_per_s"]
        print(f"{'held segments/s':28s} {h['base']:10.0f} {h['now']:10.0f} {h['ratio']:8.1f}  {h['target']}")
    for key in (k for k in COMMANDS if k in res):
        r = res[key]
        # the ratio as the target states it: base/now for "faster", now/base for "the time"
        ratio = 1 / r["now_over_base"] if r["target"].startswith("base/now") else r["now_over_base"]
        print(f"{key:28s} {r['base']:10.1f} {r['now']:10.1f} {ratio:8.2f}  {r['target']}")
    if "floors" in res:
        print(f"\n{'command':28s} {'target s':>9s} {'now s':>7s} {'floor s':>8s} "
              f"{'with libraries s':>16s} {'ideal split s':>13s}  (bench_limits.py, this run)")
        for key in (k for k in FLOOR_KEYS if k in res and k in res["floors"]):
            r, f = res[key], res["floors"][key]
            below = "  the target is below the floor" if r["target_s"] < f["floor_required_s"] else ""
            print(f"{key:28s} {r['target_s']:9.2f} {r['now']:7.2f} {f['floor_mujoco_s']:8.2f} "
                  f"{f['floor_required_s']:16.2f} {f['ideal_split_s']:13.2f}{below}")
    if "tests" in res:
        t = res["tests"]
        print(f"{'tests (common ids) s':28s} {t['base_s']:10.1f} {t['now_s']:10.1f} "
              f"{t['now_over_base']:8.2f}  {t['target']} ({t['common_ids']} ids)")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
