"""Start-up cost: a sweep's run on warm disk caches imports none of the heavy modules.

sympy (the derivations), scipy.integrate and scipy.optimize (the scipy backends) and
matplotlib (the figures) cost about a second of every command; the compiled backend
reads its generated right-hand sides from the disk cache and needs none of them.  Each
check runs in a fresh interpreter (``sys.executable``), because this test process has
imported all of them already; a spy on ``sys.meta_path`` there records who imported a
heavy module first, so that a failure names the import chain.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

HEAVY = ("sympy", "scipy.integrate", "scipy.optimize", "matplotlib")

#: heavy modules a system's quick run with checks genuinely needs, and why
NEEDED = {
    "sphericle": {
        "sympy": "its checks ignore quick: exact controllability and observability ranks with the "
                 "variant's parameters as rationals, and the printed formulas against the derivation; "
                 "and the straight scenario's linear longitudinal side evaluates the cached symbolic "
                 "model (srepr read back, parameters substituted) before its scipy.linalg.expm",
    },
}

#: the sweep/variant-mode snippet; the order puts the system that needs sympy last, so
#: that the other two cannot hide an import of it behind the sphericle's
ORDER = ("shell_pendulum", "butterfly", "sphericle")

_SPY = r'''
import json, sys, traceback
HEAVY, ROOT = json.loads(sys.argv[1]), sys.argv[2]
first = {}


class Spy:
    """Records the import chain of the first import of each heavy module (imports nothing)."""

    def find_spec(self, name, path=None, target=None):
        top = next((h for h in HEAVY if name == h or name.startswith(h + ".")), None)
        if top is not None and top not in first:
            frames = [f for f in traceback.extract_stack()[:-1] if not f.filename.startswith("<frozen")]
            ours = [f"{f.filename[len(ROOT) + 1:]}:{f.lineno}: {f.line}" for f in frames
                    if f.filename.startswith(ROOT + "/") and "/.venv/" not in f.filename]
            last = frames[-1]         # the importing line itself: numba's, say, when outside the project
            outside = [] if last.filename.startswith(ROOT + "/") and "/.venv/" not in last.filename else [
                f"(imported by {last.filename}:{last.lineno}: {last.line})"]
            first[top] = ours[-8:] + outside
        return None


sys.meta_path.insert(0, Spy())


def heavy_loaded():
    return {h for h in HEAVY if h in sys.modules}
'''

_RUN = _SPY + r'''
from crossval.core.harness import plan, run
from crossval.systems import get_system

report = {}
for name in json.loads(sys.argv[3]):
    before = heavy_loaded()
    s = get_system(name)
    p = s.load(s.model_paths()[0])
    first_scenario = next(iter(s.scenarios(p, True)))
    if sys.argv[4] == "warm":      # derive and compile what a quick run needs (a cold cache uses sympy)
        pl = plan(s, quick=True, checks=True)
        s.prepare(pl.params, [side for _, side in pl.tasks])
    else:                          # the sweep/variant mode, one scenario (every side kind, the checks)
        run(s, scenarios=[first_scenario], quick=True, checks=True)
    report[name] = {m: first.get(m, ["(no chain recorded)"]) for m in sorted(heavy_loaded() - before)}
print(json.dumps(report))
'''

_CHECKS = _SPY + r'''
from crossval.systems import get_system

s = get_system(json.loads(sys.argv[3])[0])
paths = s.model_paths()
s.checks(s.combine([(f, s.load(f)) for f in paths]), paths, False)
print(json.dumps({m: first.get(m, ["(no chain recorded)"]) for m in sorted(heavy_loaded())}))
'''

_IMPORT = _SPY + r'''
from crossval.systems import get_system

for name in json.loads(sys.argv[3]):
    s = get_system(name)
    s.load(s.model_paths()[0])
print(json.dumps({m: first.get(m, ["(no chain recorded)"]) for m in sorted(heavy_loaded())}))
'''


def _child(script: str, systems=ORDER, mode: str = "run") -> dict:
    done = subprocess.run([sys.executable, "-c", script, json.dumps(HEAVY), str(ROOT), json.dumps(systems),
                           mode],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"child failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


def _explain(found: dict) -> str:
    return "\n".join(f"{mod} was imported through:\n    " + "\n    ".join(chain) for mod, chain in found.items())


def test_importing_and_loading_the_systems_imports_no_heavy_module():
    """get_system and load of every built-in system: no derivation, no figure, no scipy solver."""
    found = _child(_IMPORT)
    assert not found, _explain(found)


@pytest.fixture(scope="module")
def warm_run() -> dict:
    """The caches warmed (a cold one derives, with sympy), then one quick scenario per system."""
    _child(_RUN, mode="warm")
    return _child(_RUN)


@pytest.mark.parametrize("system", ORDER)
def test_quick_run_on_warm_caches_imports_no_heavy_module(warm_run, system):
    found = {m: chain for m, chain in warm_run[system].items() if m not in NEEDED.get(system, {})}
    assert not found, f"{system}: " + _explain(found)


def test_the_shell_pendulums_cached_derivation_checks_import_no_sympy():
    """The full report's checks of the shell pendulum (the print against the derivation), served
    from a warm cache: they read records back and derive nothing."""
    _child(_CHECKS, ("shell_pendulum",))             # warms the cache (a cold one derives)
    found = _child(_CHECKS, ("shell_pendulum",))
    assert "sympy" not in found, _explain(found)


def test_the_cache_key_keeps_sympys_version():
    """The key reads sympy's version from the distribution's metadata (no import): the same
    string sympy reports, so a changed sympy still changes every key."""
    import sympy

    from analytic.held import codegen
    assert f" sympy {sympy.__version__} " in codegen.environment_key()
