"""The equation-level check's speed: ``crossval equations SYSTEM`` with 1,000 states per model.

Each bundled system (and the turntable, through ``--systems``) is run twice in a fresh
interpreter, warm (the derivation cache filled by the first run); the best wall time of the
two is printed beside the check's own time (``wall_s`` of the JSON: sampling, MuJoCo and the
models, without the interpreter's start and imports), its stages (``stages_s``: the reference
runs, building the models, drawing the states, evaluating them on the processes, judging) and
the number of (model, twin) pairs.
Our aim for one system: <= 2 s warm on this 2-core machine.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AIM_S = 2.0
CASES = [("shell_pendulum", []), ("sphericle", []), ("butterfly", []),
         ("turntable", ["--systems", str(ROOT / "examples" / "turntable" / "turntable_system.py")])]


def one(system: str, extra: list[str], out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "crossval.cli", *extra, "equations", system, "--states",
                    "1000", "--quiet", "--json", str(out)], check=True, capture_output=True,
                   cwd=ROOT)
    return time.perf_counter() - t0


def main() -> None:
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for system, extra in CASES:
            out = Path(tmp) / f"{system}.json"
            walls = [one(system, extra, out) for _ in range(2)]
            data = json.loads(out.read_text())
            pairs = len({(r["model"], r["twin"]) for r in data["records"]})
            rows[system] = {"wall_s": min(walls), "check_s": data["wall_s"], "pairs": pairs,
                            "states": data["states"], "passed": data["passed"],
                            "stages_s": data["stages_s"],
                            "aim_met": min(walls) <= AIM_S}
    names = ("references", "models", "sampling", "evaluation", "judging")
    print(f"{'system':16s} {'pairs':>5s} {'wall [s]':>9s} {'check [s]':>9s}  "
          + " ".join(f"{n[:10]:>10s}" for n in names) + f"  aim <= {AIM_S:g} s")
    for name, r in rows.items():
        print(f"{name:16s} {r['pairs']:5d} {r['wall_s']:9.2f} {r['check_s']:9.2f}  "
              + " ".join(f"{r['stages_s'].get(n, float('nan')):10.2f}" for n in names)
              + f"  {'met' if r['aim_met'] else 'missed'}")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
