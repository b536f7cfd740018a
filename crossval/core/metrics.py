"""Comparison metrics on trajectories sampled at the same instants.

Each metric is a plain function of two trajectories and a signal name, so
that it can be tested on synthetic data with a known answer (the
cross-validation itself cannot see a fault that both sides share).
"""
from __future__ import annotations

import numpy as np

from .trajectory import Trajectory


def _same_instants(ref: Trajectory, cand: Trajectory) -> None:
    if len(ref.time) != len(cand.time) or np.max(np.abs(ref.time - cand.time)) > 1e-12:
        raise ValueError(f"{ref.label} and {cand.label} are not sampled at the same instants")


def difference(ref: Trajectory, cand: Trajectory, name: str, window: slice | None = None) -> np.ndarray:
    """``cand[name] - ref[name]`` (inputs too: a name in ``inputs`` is compared per period)."""
    _same_instants(ref, cand)
    if name in ref.inputs and name not in ref:
        d = np.asarray(cand.inputs[name], float) - np.asarray(ref.inputs[name], float)
    else:
        d = np.asarray(cand[name], float) - np.asarray(ref[name], float)
    return d if window is None else d[window]


def max_abs(ref: Trajectory, cand: Trajectory, name: str, window: slice | None = None) -> float:
    """Largest absolute difference; for vector samples, of the Euclidean norm per sample."""
    d = difference(ref, cand, name, window)
    if d.ndim > 1:
        d = np.linalg.norm(d.reshape(len(d), -1), axis=1)
    return float(np.max(np.abs(d)))


def rms(ref: Trajectory, cand: Trajectory, name: str, window: slice | None = None) -> float:
    """Root-mean-square difference; for vector samples, of the Euclidean norm per sample."""
    d = difference(ref, cand, name, window)
    if d.ndim > 1:
        d = np.linalg.norm(d.reshape(len(d), -1), axis=1)
    return float(np.sqrt(np.mean(d ** 2)))


def peak_abs(traj: Trajectory, name: str, window: slice | None = None) -> float:
    """Largest absolute value of one signal or diagnostic (devices, premises)."""
    x = np.asarray(traj[name], float)
    return float(np.max(np.abs(x if window is None else x[window])))


def motion(values, norm: str = "max") -> float:
    """How far a sampled observable moves from its first value: the error of a candidate that
    stayed where it started, which a ``"max"`` tolerance must be below to mean anything
    (:attr:`~crossval.core.contract.Comparison.scale`). ``values`` (n,) or (n, k) (rows: the
    vector's norm); ``norm`` ``"max"`` (largest) or ``"rms"``. Non-finite samples are left out;
    infinite for an observable that never moves (a residual that should stay 0)."""
    v = np.asarray(values, float)
    d = v - v[:1]
    if d.ndim > 1:
        d = np.linalg.norm(d.reshape(len(d), -1), axis=1)
    d = np.abs(d[np.isfinite(d)])
    moved = (float(np.max(d, initial=0.0)) if norm == "max"
             else float(np.sqrt(np.mean(d ** 2))) if d.size else 0.0)
    return moved if moved > 0.0 else float("inf")


def observed_order(steps, errors) -> float:
    """Least-squares slope of ``log(error)`` against ``log(step)``."""
    return float(np.polyfit(np.log(np.asarray(steps, float)), np.log(np.asarray(errors, float)), 1)[0])


def richardson(coarse: np.ndarray, fine: np.ndarray, order: float, ratio: float = 2.0) -> np.ndarray:
    """Richardson extrapolation of a quantity computed at step ``h`` (coarse) and ``h / ratio``.

    ``fine + (fine - coarse) / (ratio**order - 1)``: removes the leading error
    term of a method of the given order.
    """
    coarse, fine = np.asarray(coarse, float), np.asarray(fine, float)
    return fine + (fine - coarse) / (ratio ** order - 1.0)


def step_doubling_estimate(coarse: np.ndarray, fine: np.ndarray, order: float,
                           ratio: float = 2.0) -> np.ndarray:
    """Estimated error of the fine result, ``|fine - coarse| / (ratio**order - 1)``."""
    return np.abs(np.asarray(fine, float) - np.asarray(coarse, float)) / (ratio ** order - 1.0)
