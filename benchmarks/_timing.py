"""Shared helpers of the benchmark scripts (one run, wall-clock; read ratios on noisy machines)."""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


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
