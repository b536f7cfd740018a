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

from .probe import Batch, TwinProbe, inertia_floor
from .spec import EquationModel, Sample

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

    def _mass(self, samples) -> np.ndarray:
        return np.array([self.model.mass_matrix(s.t, s.x, s.tau) for s in samples], float)

    def values(self, b: Batch, mass: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(P, scale, bound)``, each (N, n), of a batch (``mass``: the model's mass matrices
        at its states, when already known)."""
        terms = b.terms()
        F = -(terms["drift"] + terms["bias"] + terms["passive"] + terms["actuator"])
        if self.with_mass:
            if mass is None:
                mass = self._mass(b.samples)
            P = np.einsum("knm,km->kn", mass, b.udot) - F
            return P, b.scale(), b.bound()
        Mred = b.reduced_inertia()
        Minv = np.linalg.inv(Mred)
        P = b.udot - np.einsum("knm,km->kn", Minv, F)
        per_term = [np.abs(np.einsum("knm,km->kn", Minv, v)) for v in terms.values()]
        scale = inertia_floor(np.max(np.stack(per_term + [np.abs(b.udot)]), axis=0), Mred, -0.5)
        return P, scale, np.einsum("knm,km->kn", np.abs(Minv), b.bound())

    def _with(self, sample: Sample, u, tau) -> Sample:
        return Sample(sample.t, self.model.set_speeds(sample.x, u), np.asarray(tau, float))

    def _group(self, s: Sample) -> list[Sample]:
        """The sample, then its structured states: zero speeds and inputs, each input alone,
        the speeds alone, the speeds reversed (module docstring)."""
        model = self.model
        u = model.speeds_of(s.x)
        tau = np.asarray(s.tau, float)
        zu, zt = np.zeros_like(u), np.zeros_like(tau)
        group = [Sample(s.t, np.asarray(s.x, float), tau), self._with(s, zu, zt)]
        for k in range(len(model.inputs)):
            e = zt.copy()
            e[k] = tau[k]
            group.append(self._with(s, zu, e))
        return group + [self._with(s, u, zt), self._with(s, -u, zt)]

    def _group_mass(self, groups: list[list[Sample]]) -> np.ndarray:
        """The model's mass matrix at every state of the groups: a function of the configuration,
        time and inputs (an input may be a prescribed coordinate), not of the speeds, so it is
        evaluated once per group and input vector."""
        out = []
        for group in groups:
            by_tau: dict[bytes, np.ndarray] = {}
            for s in group:
                key = np.asarray(s.tau, float).tobytes()
                if key not in by_tau:
                    by_tau[key] = np.asarray(self.model.mass_matrix(s.t, s.x, s.tau), float)
                out.append(by_tau[key])
        return np.array(out, float)

    def split(self, samples: list[Sample]) -> Parts:
        """Every sample's residual and its parts (module docstring)."""
        model = self.model
        groups = [self._group(s) for s in samples]
        per = len(groups[0]) if groups else 0          # the sample and 3 + n_inputs states
        b = self.probe.grouped(groups)
        N, n = len(samples), len(model.speed_index)
        masses = self._group_mass(groups) if self.with_mass else None
        mass = None if masses is None else masses[::per]
        Pa, sa, ba = self.values(b, masses)
        Pa, sa, ba = Pa.reshape(N, per, n), sa.reshape(N, per, n), ba.reshape(N, per, n)
        P, scale, bound = Pa[:, 0], sa[:, 0], ba[:, 0]
        Ps, ss = Pa[:, 1:], sa[:, 1:]
        ni = len(model.inputs)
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
            inertia = Mred - mass
            diag = np.sqrt(np.abs(np.diagonal(Mred, axis1=1, axis2=2)))
            inertia_scale = np.einsum("ki,kj->kij", diag, diag)
            terms = b.terms()
            residual = sum(v.reshape(N, per, n)[:, 0] for v in terms.values())
        return Parts(list(samples), residual, scale, bound, parts, scales, inertia,
                     inertia_scale, steps)

    def per_speed(self, sample: Sample, step: float) -> tuple[np.ndarray, np.ndarray]:
        """At one state: the odd part's coefficient of each speed (n_eq, n_speeds) and the even
        part of each speed alone (its centrifugal term, n_eq x n_speeds), for naming."""
        u = self.model.speeds_of(sample.x)
        zt = np.zeros_like(np.asarray(sample.tau, float))
        group = [self._with(sample, np.zeros_like(u), zt)]
        for j in range(len(u)):
            e = np.zeros_like(u)
            e[j] = u[j]
            group += [self._with(sample, e, zt), self._with(sample, -e, zt)]
        P = self.values(self.probe.batch(group, [(step,) if step else None] * len(group)))[0]
        odd = np.zeros((len(u), len(u)))
        even = np.zeros((len(u), len(u)))
        for j in range(len(u)):
            if u[j] != 0.0:
                Pp, Pm = P[1 + 2 * j], P[2 + 2 * j]
                odd[:, j] = (Pp - Pm) / (2.0 * u[j])
                even[:, j] = (Pp + Pm) / 2.0 - P[0]
        return odd, even
