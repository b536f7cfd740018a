"""The equation-level check's speed: ``crossval equations SYSTEM`` with 1,000 states per model.

    python benchmarks/bench_equations.py [--base COMMIT] [--repeat 2]

Each bundled system (and the turntable, through ``--systems``) is run ``--repeat`` times in a
fresh interpreter, warm (the derivation cache filled by a first run, and Python's bytecode cache
by ``compileall``: Python fills it on import too, except where ``PYTHONDONTWRITEBYTECODE`` is
set, as on this machine); the best wall time and
the median are printed beside the best run's own time of the check (``wall_s`` of the JSON:
sampling, MuJoCo and the models, without the interpreter's start and imports), its stages
(``stages_s``: the reference runs, building the models, drawing the states, evaluating them on
the processes, judging; "references beside" is the reference runs' time where they run on
the pool during the evaluation) and the number of (model, twin) pairs.  With ``--base`` the commit is unpacked beside
(``git archive``) and run with the same virtual environment, base and now alternately, so
that the ratio comes from one run of this noisy machine.
Our aim for one system: <= 2 s warm on this 2-core machine.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AIM_S = 2.0
SYSTEMS = ("shell_pendulum", "sphericle", "butterfly", "turntable")
STAGES = ("references", "models", "sampling", "evaluation", "judging", "references beside")


def one(tree: Path, system: str, out: Path) -> tuple[float, dict]:
    """Wall time [s] of one ``crossval equations`` of ``system`` with the code of ``tree``, and
    its JSON."""
    extra = (["--systems", str(tree / "examples" / "turntable" / "turntable_system.py")]
             if system == "turntable" else [])
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "crossval.cli", *extra, "equations", system, "--states",
                    "1000", "--quiet", "--json", str(out)], check=True, capture_output=True,
                   cwd=tree, env=env)
    wall = time.perf_counter() - t0
    return wall, json.loads(out.read_text())


def row(runs: list[tuple[float, dict]]) -> dict:
    """The best run (its wall time, its check's own time and stages), and the median wall."""
    wall, data = min(runs, key=lambda r: r[0])
    return {"wall_s": wall, "median_wall_s": float(statistics.median(w for w, _ in runs)),
            "check_s": data["wall_s"],
            "pairs": len({(r["model"], r["twin"]) for r in data["records"]}),
            "states": data["states"], "passed": data["passed"],
            "stages_s": data.get("stages_s", {}), "aim_met": wall <= AIM_S}


def unpack(commit: str, into: Path) -> Path:
    archive = subprocess.run(["git", "archive", commit], cwd=ROOT, capture_output=True, check=True)
    with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
        tar.extractall(into, filter="data")
    return into


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", default=None, help="a commit to time beside this checkout")
    ap.add_argument("--repeat", type=int, default=5, help="runs of each command")
    args = ap.parse_args()
    rows: dict = {"now": {}, "base": {}}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"now": ROOT}
        if args.base:
            trees["base"] = unpack(args.base, Path(tmp) / "base")
        for tree in trees.values():          # Python's bytecode cache, filled as on import
            subprocess.run([sys.executable, "-m", "compileall", "-q", "crossval", "analytic",
                            "examples"], cwd=tree, check=True, capture_output=True)
        for system in SYSTEMS:
            runs: dict = {k: [] for k in trees}
            outs = {k: Path(tmp) / f"{k}_{system}.json" for k in trees}
            for k in trees:                                  # warm each tree's caches first
                one(trees[k], system, outs[k])
            for _ in range(args.repeat):
                for k in trees:
                    runs[k].append(one(trees[k], system, outs[k]))
            for k in trees:
                rows[k][system] = row(runs[k])
    print(f"{'system':16s} {'pairs':>5s} {'wall [s]':>9s} {'median':>7s} {'check [s]':>9s}  "
          + " ".join(f"{n.split()[-1][:10]:>10s}" for n in STAGES) + f"  aim <= {AIM_S:g} s"
          + ("   base [s]  now/base" if args.base else ""))
    for name, r in rows["now"].items():
        line = (f"{name:16s} {r['pairs']:5d} {r['wall_s']:9.2f} {r['median_wall_s']:7.2f} "
                f"{r['check_s']:9.2f}  "
                + " ".join(f"{r['stages_s'].get(n, float('nan')):10.2f}" for n in STAGES)
                + f"  {'met' if r['aim_met'] else 'missed':10s}")
        if args.base:
            b = rows["base"][name]["wall_s"]
            line += f" {b:9.2f}  {r['wall_s'] / b:8.2f}"
        print(line)
    print(json.dumps(rows if args.base else rows["now"]))


if __name__ == "__main__":
    main()
