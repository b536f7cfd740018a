"""The many-state forms of a model's and a map's functions, against their one-state forms.

A system may give ``rhs_many``, ``mass_matrix_many``, ``with_speeds_many`` (on the model) and
``put_many``, ``jacobian_many``, ``drift_many`` (on the twin's map): the same functions over
arrays of states, a speed-up only.  The check uses them at every state it evaluates, so at
every ``MAP_EVERY``-th sample it compares each with its one-state form at all the rows the
evaluation used it at for that sample: the sample and its structured states
(:mod:`.structured`; the mass matrix and the Jacobian once per input vector among them, as
they are evaluated), and for the map also two points along the sample's flow (where the map's
differences are taken).  Each entry is compared
relative to itself, at least to ``FLOOR`` of the largest entry of its row (of its field, for
the map), so that neither a large entry elsewhere nor an entry that rounds to zero decides;
a NaN on either side counts as a difference.
"""
from __future__ import annotations

import numpy as np

from .mapped import Mapped, from_put
from .probe import TwinProbe, distinct

#: the names of the comparisons (the terms of the "state map" record)
MANY_FORMS = {"rhs": "rhs_many matches rhs", "mass": "mass_matrix_many matches mass_matrix",
              "speeds": "with_speeds_many matches with_speeds",
              "jacobian": "jacobian_many matches jacobian", "drift": "drift_many matches drift",
              "put": "put_many matches put"}
#: an entry is compared relative to itself, but to no less than this much of its row's largest
FLOOR = 1e-4
MANY_TOLERANCE = (1e-10, "the same arithmetic on arrays, equal to rounding entry by entry "
                         "(numpy's elementary functions may differ from the C library's in the "
                         "last bit; an entry is taken relative to itself, at least 1e-4 of its "
                         "row's largest, so 1e-16 of rounding shows as at most 1e-12)")


def relative(many: np.ndarray, one: np.ndarray) -> np.ndarray:
    """Per row, the largest ``|many - one| / max(|one|, FLOOR max|one of the row|)``; inf where
    either is NaN or where ``one`` is all zeros and ``many`` is not."""
    many, one = np.asarray(many, float), np.asarray(one, float)
    mag = np.abs(one)
    floor = np.maximum(FLOOR * np.max(mag, axis=1, initial=0.0, keepdims=True),
                       np.finfo(float).tiny)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.abs(many - one) / np.maximum(mag, floor)
    r = np.where(np.isnan(r), np.inf, r)
    return np.max(r, axis=1, initial=0.0)


def _mapped_relative(many: Mapped, one: Mapped) -> np.ndarray:
    """:func:`relative` field by field (each field's entries against its own largest)."""
    out = relative(many.time[:, None], one.time[:, None])
    for name, values in one.fields.items():
        out = np.maximum(out, relative(many.fields[name], values))
    return out


def compare(probe: TwinProbe, rows: dict) -> dict[str, np.ndarray]:
    """Each many-state form the model and the map have against its one-state form, at the rows
    the evaluation uses it at: ``rows["states"]`` (the samples and their structured states:
    the right-hand side, the speeds, the drift), ``rows["inputs"]`` (one per configuration
    and input vector: the mass matrix, the Jacobian) and ``rows["map"]`` (those and the flow
    points: the map), each ``(T, X, TAU)``. Returns ``{name: (K,) relative difference}`` per
    row of its set."""
    model, twin = probe.model, probe.twin
    out = {}
    T, X, TAU = rows["states"]
    XDOT = model.rhs_rows(T, X, TAU)
    if model.rhs_many is not None:
        one = np.array([np.asarray(model.rhs(*r), float) for r in zip(T, X, TAU)])
        out[MANY_FORMS["rhs"]] = relative(XDOT, one.reshape(XDOT.shape))
    if model.with_speeds_many is not None:
        U = X[:, list(model.speed_index)][::-1].copy()      # other speeds than the rows' own
        one = np.array([model.set_speeds(x, u) for x, u in zip(X, U)], float)
        out[MANY_FORMS["speeds"]] = relative(model.set_speeds_many(X, U), one)
    if twin.drift_many is not None:
        one = np.array([np.asarray(twin.drift(t, x, tau, xdot), float)
                        for t, x, tau, xdot in zip(T, X, TAU, XDOT)])
        out[MANY_FORMS["drift"]] = relative(probe.drifts(T, X, TAU, XDOT, None)[0],
                                            one.reshape(len(T), -1))
    T, X, TAU = rows["inputs"]
    if model.mass_matrix_many is not None:
        one = np.array([np.asarray(model.mass_matrix(*r), float) for r in zip(T, X, TAU)])
        out[MANY_FORMS["mass"]] = relative(model.mass_rows(T, X, TAU).reshape(len(T), -1),
                                           one.reshape(len(T), -1))
    if twin.jacobian_many is not None:
        one = np.array([np.asarray(twin.jacobian(*r), float) for r in zip(T, X, TAU)])
        out[MANY_FORMS["jacobian"]] = relative(probe.jacobians(T, X, TAU).reshape(len(T), -1),
                                               one.reshape(len(T), -1))
    T, X, TAU = rows["map"]
    if twin.put_many is not None:
        one = from_put(probe._inputs, twin.put, probe.m, T, X, TAU)
        out[MANY_FORMS["put"]] = _mapped_relative(probe.mapped(T, X, TAU), one)
    return out


#: the row set each comparison is made at (:func:`compare`)
_ROWS = {"rhs": "states", "speeds": "states", "drift": "states", "mass": "inputs",
         "jacobian": "inputs", "put": "map"}


def at_samples(probe: TwinProbe, structured, steps: np.ndarray, per: int) -> list[dict]:
    """Per sample, the largest difference of each many-state form over the rows the evaluation
    derived from it: ``structured = (T, X, TAU)``, ``per`` rows per sample (its group), and for
    the map also the sample's flow at ``+- steps`` (s)."""
    model = probe.model
    T, X, TAU = structured
    R = len(T) // per if per else 0
    if R == 0 or not _has_forms(probe):
        return [{} for _ in range(R)]
    heads = np.arange(R) * per
    group = np.repeat(np.arange(R), per)
    XDOT = model.rhs_rows(T[heads], X[heads], TAU[heads])
    s = np.concatenate([steps, -np.asarray(steps, float)])
    ft, fx, ftau = probe.flows(np.tile(T[heads], 2), np.tile(X[heads], (2, 1)),
                               np.tile(TAU[heads], (2, 1)), np.tile(XDOT, (2, 1)), s)
    first, _ = distinct(group, TAU)
    rows = {"states": (T, X, TAU), "inputs": (T[first], X[first], TAU[first]),
            "map": (np.concatenate([T, ft]), np.concatenate([X, fx]),
                    np.concatenate([TAU, ftau]))}
    owners = {"states": group, "inputs": group[first],
              "map": np.concatenate([group, np.arange(R), np.arange(R)])}
    got = compare(probe, rows)
    out = [{} for _ in range(R)]
    for form, name in MANY_FORMS.items():
        if name in got:
            worst = np.zeros(R)
            np.maximum.at(worst, owners[_ROWS[form]], got[name])
            for r in range(R):
                out[r][name] = float(worst[r])
    return out


def _has_forms(probe: TwinProbe) -> bool:
    model, twin = probe.model, probe.twin
    return any(f is not None for f in (model.rhs_many, model.mass_matrix_many,
                                       model.with_speeds_many, twin.jacobian_many,
                                       twin.drift_many, twin.put_many))


def terms(states) -> list:
    """The record terms of the comparisons, from the states that carry them."""
    from .records import EquationTerm
    limit = MANY_TOLERANCE[0]
    names = []
    for s in states:
        names += [n for n in s.many_forms if n not in names]
    out = []
    for name in names:
        rel = float(np.max([s.many_forms[name] for s in states if name in s.many_forms]))
        flagged = not rel <= limit
        text = (f"{name.split()[0]} differs from its one-state form: up to {rel:.3g} of the "
                "values (relative)" if flagged else f"{name} ({rel:.1e} relative)")
        out.append(EquationTerm("kinematics", name, rel, rel, None, flagged, text))
    return out
