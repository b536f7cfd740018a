"""How many local cores a run may use by default.

Work is shared out by :mod:`crossval.core.scheduler` (simulations and checks) and
:mod:`crossval.core.drawing` (figures), both on forked processes.
"""
from __future__ import annotations

import os


def default_jobs() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
