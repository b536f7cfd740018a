"""The conformance checks every system passes (as dm_control's domains test), for any System.

:func:`check_conformance` runs them on one system: the bundled models load and
validate; a quick run gives finite observables and judged records; a parallel
run is bit-identical to a serial one; every judged record carries the reason
of its tolerance; the records keep the stable ``summary.json`` layout.  The
project's ``tests/test_conformance.py`` runs it over the registry; a user calls
it in their own tests.
"""
from __future__ import annotations

import json
import math

import numpy as np

from crossval.core.contract import System
from crossval.core.harness import RunResult, run
from crossval.core.trajectory import Trajectory

#: the summary.json layout of one case
KEYS = {"system": str, "scenario": str, "reference": str, "candidate": str, "metric": str,
        "value": float, "tolerance": (float, type(None)), "passed": bool, "wall_s": float,
        "bound": str, "note": str, "model": str, "premise": bool, "expected": bool, "verdict": str}


def check_identity(system: System) -> None:
    assert isinstance(system, System), f"{system!r} is not a System"
    for attr in ("name", "title", "citation", "models", "required_names"):
        assert getattr(system, attr, None), f"{system!r}: empty {attr}"


def check_models(system: System) -> None:
    for path in system.model_paths():
        assert path.is_file(), f"{system.name}: bundled model {path} is missing"
        system.load(path)


def check_finite(system: System, result: RunResult) -> None:
    assert result.scenarios, f"{system.name}: no scenario ran"
    for sc, res in result.scenarios.items():
        assert res.runs, f"{system.name}/{sc}: no side ran"
        for label, traj in res.runs.items():
            assert isinstance(traj, Trajectory) and traj.label == label, (sc, label)
            assert len(traj.time) > 1 and traj.signals, f"{system.name}/{sc}/{label}: empty"
            assert traj.finite(), f"{system.name}/{sc}/{label}: non-finite observables"
        assert res.records, f"{system.name}/{sc}: nothing judged"


def check_parallel_equals_serial(system: System, serial: RunResult, parallel: RunResult) -> None:
    """Every scenario of ``parallel`` (which may run a subset) is bit-identical to ``serial``'s."""
    assert parallel.scenarios and set(parallel.scenarios) <= set(serial.scenarios)
    for sc in parallel.scenarios:
        a, b = serial.scenarios[sc], parallel.scenarios[sc]
        assert a.runs.keys() == b.runs.keys(), sc
        for label in a.runs:
            for name, v in a.runs[label].signals.items():
                np.testing.assert_array_equal(v, b.runs[label].signals[name],
                                              err_msg=f"{system.name}/{sc}/{label}/{name}")
    # wall times are reported, never judged, and differ from run to run: not compared
    key = lambda rs: [(r.scenario, r.reference, r.candidate, r.metric, r.value) for r in rs  # noqa: E731
                      if not r.metric.endswith("wall_s") and r.scenario in parallel.scenarios]
    assert key(serial.records) == key(parallel.records)


def check_reasons(system: System, result: RunResult) -> None:
    missing = [(r.scenario, r.candidate, r.metric) for r in result.records
               if r.tolerance is not None and not r.note.strip()]
    assert not missing, f"{system.name}: judged records without a tolerance reason: {missing}"


def check_layout(system: System, result: RunResult) -> None:
    for r in result.records:
        d = json.loads(json.dumps(r.to_json()))
        assert set(d) == set(KEYS), set(d) ^ set(KEYS)
        for key, kind in KEYS.items():
            ok = isinstance(d[key], kind) or (kind is float and isinstance(d[key], int))
            assert ok, (key, d)
        assert d["system"] == system.name
        assert d["bound"] in ("max", "min") and d["verdict"] in ("ok", "fail", "info", "outside")
        assert math.isfinite(d["wall_s"])


def quick_runs(system: System) -> tuple[RunResult, RunResult]:
    """The system's quick run of every scenario on one process, and of its first on two."""
    serial = run(system, quick=True, jobs=1, checks=False)
    return serial, run(system, scenarios=[next(iter(serial.scenarios))], quick=True, jobs=2,
                       checks=False)


def check_conformance(system: System) -> None:
    """Every conformance check on ``system``; an AssertionError names the first that fails."""
    check_identity(system)
    check_models(system)
    serial, parallel = quick_runs(system)
    check_finite(system, serial)
    check_parallel_equals_serial(system, serial, parallel)
    check_reasons(system, serial)
    check_layout(system, serial)
