"""Simulation results: one object with time, observables and metadata."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Trajectory:
    """Observables sampled at the hold instants ``t_k``.

    ``outputs`` maps observable names to arrays of the same length as ``time``
    (SI units, names documented by the system module); ``inputs`` holds the
    held input of each period (length ``len(time) - 1``).  ``metadata`` keeps
    integrator settings, counts, wall time, constraint violations...
    """

    label: str
    time: np.ndarray
    outputs: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)

    @property
    def wall_s(self) -> float:
        return float(self.metadata.get("wall_s", 0.0))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.outputs[name]
