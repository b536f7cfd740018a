"""Shared helpers of the benchmark scripts (one run, wall-clock; read ratios on noisy machines)."""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mujoco
import mujoco.rollout


def rate(fn, n: int) -> float:
    """Calls per second of ``fn(n)``, which performs ``n`` operations."""
    t0 = time.perf_counter()
    fn(n)
    return n / (time.perf_counter() - t0)


def parser(doc: str) -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-report", action="store_true", help="do not time the report section")
    return ap


def report_seconds(system) -> float:
    """Wall time of ``system.report`` into a temporary folder."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        system.report(Path(tmp))
        return time.perf_counter() - t0


class SteppingClock:
    """Process CPU time [s] spent inside MuJoCo's stepping calls while active.

    ``mujoco.mj_step`` and ``mujoco.rollout.Rollout.rollout`` (which the
    module-level ``rollout`` calls) are wrapped for the duration of the
    ``with`` block; callers look both up at call time, so every call is seen.
    """

    def __init__(self):
        self.seconds, self.calls = 0.0, 0
        self._overhead = 0.0

    def _timed(self, fn):
        def wrapper(*args, **kwargs):
            t0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds += time.process_time() - t0
                self.calls += 1
        return wrapper

    def _calibrate(self) -> float:
        """The clock's own cost per call [s] (two clock reads and the call), on an empty call."""
        probe = self._timed(lambda: None)
        n = 20_000
        t0 = time.process_time()
        for _ in range(n):
            probe()
        per_call = (time.process_time() - t0) / n
        self.seconds, self.calls = 0.0, 0
        return per_call

    def __enter__(self):
        self._overhead = self._calibrate()
        self._saved = (mujoco.mj_step, mujoco.rollout.Rollout.rollout)
        mujoco.mj_step = self._timed(self._saved[0])
        mujoco.rollout.Rollout.rollout = self._timed(self._saved[1])
        return self

    def __exit__(self, *exc):
        mujoco.mj_step, mujoco.rollout.Rollout.rollout = self._saved

    @property
    def mujoco_s(self) -> float:
        return max(0.0, self.seconds - self.calls * self._overhead)
