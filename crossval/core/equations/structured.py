"""One state's residual split into terms, by evaluation at structured states (no fitting).

At a state ``(q, u, tau)`` the residual of each equation is a function ``P(q, u, tau)``:

* with the model's mass matrix ``M_m``: ``P = M_m u'_model - F``, where ``F = J^T
  (qfrc_actuator + qfrc_passive - qfrc_bias - M a0)`` is MuJoCo's generalized force; the
  full residual is ``r = P + (J^T M J - M_m) u'_model`` (the *inertia* part);
* without one: the acceleration difference ``P = u'_model - (J^T M J)^-1 F``.

``P`` is split exactly, by evaluating it at other states with the same configuration::

    configuration        P(q, 0, 0)                           gravity, springs
    input k              P(q, 0, tau_k e_k) - P(q, 0, 0)      linear: coefficient P / tau_k
    velocity, odd        [P(q, u, 0) - P(q, -u, 0)] / 2       damping
    velocity, even       [P(q, u, 0) + P(q, -u, 0)] / 2 - P(q, 0, 0)   Coriolis, centrifugal
    input-speed coupling P(q, u, tau) - (the above)           rheonomic cross terms

so the parts add up to ``P(q, u, tau)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mapped import Mapped
from .probe import Batch, TwinProbe, distinct, inertia_floor
from .spec import EquationModel, Sample
from .stencil import flow_steps

#: the parts' names in the order they are reported: (kind, name)
CONFIGURATION = ("configuration", "gravity and springs")
ODD = ("velocity", "odd in the speeds (damping)")
EVEN = ("velocity", "even in the speeds (Coriolis, centrifugal)")
COUPLING = ("input", "input-speed coupling")


@dataclass
class Parts:
    """Every state's residual (N, n) and its parts, each with the scale it is judged by."""

    samples: list[Sample]
    residual: np.ndarray
    scale: np.ndarray
    bound: np.ndarray
    parts: dict[tuple[str, str], np.ndarray]
    part_scales: dict[tuple[str, str], np.ndarray]
    #: (N, n, n): J^T M J - M_model, and the entry scale sqrt(|M_ii M_jj|), with a mass matrix
    inertia: np.ndarray | None
    inertia_scale: np.ndarray | None
    steps: np.ndarray

    @property
    def taus(self) -> np.ndarray:
        return np.array([s.tau for s in self.samples], float).reshape(len(self.samples), -1)


def concatenate(runs: list[Parts]) -> Parts:
    """The parts of consecutive runs of samples as one (the order kept)."""
    if len(runs) == 1:
        return runs[0]

    def cat(get):
        values = [get(r) for r in runs]
        return None if values[0] is None else np.concatenate(values)
    first = runs[0]
    return Parts([s for r in runs for s in r.samples], cat(lambda r: r.residual),
                 cat(lambda r: r.scale), cat(lambda r: r.bound),
                 {k: cat(lambda r, k=k: r.parts[k]) for k in first.parts},
                 {k: cat(lambda r, k=k: r.part_scales[k]) for k in first.part_scales},
                 cat(lambda r: r.inertia), cat(lambda r: r.inertia_scale),
                 cat(lambda r: r.steps))


class Splitter:
    """Evaluates and splits ``P`` (module docstring) of one model against one twin."""

    def __init__(self, model: EquationModel, probe: TwinProbe):
        self.model, self.probe = model, probe
        self.with_mass = model.mass_matrix is not None

    def values(self, b: Batch, mass: np.ndarray | None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(P, scale, bound)``, each (N, n), of a batch (``mass``: the model's mass matrices
        at its states, when it has one)."""
        terms = b.terms()
        F = -(terms["drift"] + terms["bias"] + terms["passive"] + terms["actuator"])
        if self.with_mass:
            P = np.einsum("knm,km->kn", mass, b.udot) - F
            return P, b.scale(), b.bound()
        Mred = b.reduced_inertia()
        Minv = np.linalg.inv(Mred)
        P = b.udot - np.einsum("knm,km->kn", Minv, F)
        per_term = [np.abs(np.einsum("knm,km->kn", Minv, v)) for v in terms.values()]
        scale = inertia_floor(np.max(np.stack(per_term + [np.abs(b.udot)]), axis=0), Mred, -0.5)
        return P, scale, np.einsum("knm,km->kn", np.abs(Minv), b.bound())

    def structured(self, samples: list[Sample]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The rows ``(T, X, TAU)`` of every sample's group: the sample, then its structured
        states (zero speeds and inputs, each input alone, the speeds alone, the speeds
        reversed: module docstring), ``4 + n_inputs`` rows per sample."""
        model = self.model
        N, ni = len(samples), len(model.inputs)
        T0 = np.array([s.t for s in samples], float)
        X0 = np.array([np.asarray(s.x, float) for s in samples], float).reshape(N, -1)
        TAU0 = np.array([np.asarray(s.tau, float) for s in samples], float).reshape(N, ni)
        U = X0[:, list(model.speed_index)]
        per = 4 + ni
        X = np.empty((N, per, X0.shape[1]))
        TAU = np.zeros((N, per, ni))
        X[:, 0], TAU[:, 0] = X0, TAU0
        zero = model.set_speeds_many(X0, np.zeros_like(U))
        for k in range(ni + 1):
            X[:, 1 + k] = zero
        for k in range(ni):
            TAU[:, 2 + k, k] = TAU0[:, k]
        X[:, 2 + ni] = model.set_speeds_many(X0, U)
        X[:, 3 + ni] = model.set_speeds_many(X0, -U)
        return np.repeat(T0, per), X.reshape(N * per, -1), TAU.reshape(N * per, ni)

    def masses(self, T, X, TAU, group) -> np.ndarray:
        """The model's mass matrix at every row: a function of the configuration, time and
        inputs (an input may be a prescribed coordinate), not of the speeds, so it is evaluated
        once per group and input vector."""
        first, inverse = distinct(group, TAU)
        return self.model.mass_rows(T[first], X[first], TAU[first])[inverse]

    def split(self, samples: list[Sample]) -> Parts:
        """Every sample's residual and its parts (module docstring)."""
        return self.split_mapped(samples)[0]

    def split_mapped(self, samples: list[Sample]) -> tuple[Parts, Mapped]:
        """:meth:`split`, and what the map wrote at each sample (its first row)."""
        model = self.model
        N, n, ni = len(samples), len(model.speed_index), len(model.inputs)
        per = 4 + ni                  # the sample, then 3 + n_inputs structured states
        T, X, TAU = self.structured(samples)
        group = np.repeat(np.arange(N), per)
        b, mapped = self.probe.evaluate(T, X, TAU, group)
        masses = self.masses(T, X, TAU, group) if self.with_mass else None
        Pa, sa, ba = self.values(b, masses)
        Pa, sa, ba = Pa.reshape(N, per, n), sa.reshape(N, per, n), ba.reshape(N, per, n)
        P, scale, bound = Pa[:, 0], sa[:, 0], ba[:, 0]
        Ps, ss = Pa[:, 1:], sa[:, 1:]
        P0 = Ps[:, 0]
        parts = {CONFIGURATION: P0}
        scales = {CONFIGURATION: np.maximum(ss[:, 0], scale)}
        total = P0.copy()
        for k, name in enumerate(model.inputs):
            parts[("input", name)] = Ps[:, 1 + k] - P0
            scales[("input", name)] = np.maximum(ss[:, 1 + k], scale)
            total = total + parts[("input", name)]
        Pp, Pm = Ps[:, 1 + ni], Ps[:, 2 + ni]
        parts[ODD] = (Pp - Pm) / 2.0
        parts[EVEN] = (Pp + Pm) / 2.0 - P0
        scales[ODD] = scales[EVEN] = np.maximum(np.maximum(ss[:, 1 + ni], ss[:, 2 + ni]), scale)
        parts[COUPLING] = P - (total + parts[ODD] + parts[EVEN])
        scales[COUPLING] = scale
        inertia = inertia_scale = None
        residual = P
        steps = b.steps.reshape(N, per)[:, 0].copy()
        if self.with_mass:
            first = np.arange(N) * per
            J = b.J[first]
            Mred = np.swapaxes(J, 1, 2) @ b.M[first] @ J
            inertia = Mred - masses[first]
            diag = np.sqrt(np.abs(np.diagonal(Mred, axis1=1, axis2=2)))
            inertia_scale = np.einsum("ki,kj->kij", diag, diag)
            terms = b.terms()
            residual = sum(v.reshape(N, per, n)[:, 0] for v in terms.values())
        return (Parts(list(samples), residual, scale, bound, parts, scales, inertia,
                      inertia_scale, steps), mapped.take(slice(0, None, per)))

    def per_speed(self, sample: Sample, step: float) -> tuple[np.ndarray, np.ndarray]:
        """At one state: the odd part's coefficient of each speed (n_eq, n_speeds) and the even
        part of each speed alone (its centrifugal term, n_eq x n_speeds), for naming."""
        model = self.model
        u = model.speeds_of(sample.x)
        n = len(u)
        x = np.asarray(sample.x, float)
        U = [np.zeros_like(u)]
        for j in range(n):
            e = np.zeros_like(u)
            e[j] = u[j]
            U += [e, -e]
        K = len(U)
        X = model.set_speeds_many(np.tile(x, (K, 1)), np.array(U, float))
        T = np.full(K, float(sample.t))
        TAU = np.zeros((K, len(model.inputs)))
        group = np.zeros(K, int)
        if step:
            candidates = [(step,)] * K
        else:
            candidates = None
            if self.probe.twin.drift is None:
                xdot = model.rhs_rows(T, X, TAU)
                candidates = [flow_steps(float(np.max(np.abs(r), initial=0.0))) for r in xdot]
        b, _ = self.probe.evaluate(T, X, TAU, group, candidates)
        P = self.values(b, self.masses(T, X, TAU, group) if self.with_mass else None)[0]
        odd = np.zeros((n, n))
        even = np.zeros((n, n))
        for j in range(n):
            if u[j] != 0.0:
                Pp, Pm = P[1 + 2 * j], P[2 + 2 * j]
                odd[:, j] = (Pp - Pm) / (2.0 * u[j])
                even[:, j] = (Pp + Pm) / 2.0 - P[0]
        return odd, even
