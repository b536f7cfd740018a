"""From the states' split residuals to records: each term's value, coefficient, flag and sentence.

A term is *flagged* when its largest value over the states, relative to the scale of the
terms at that state, exceeds the tolerance.  A correct model flags nothing.  Each flagged
term gets one plain sentence naming the equation and what differs: an input's coefficient
(``-1.000 x motor_torque``), the speed whose damping differs, the speeds whose products
differ, the inertia entry, the constraint.
"""
from __future__ import annotations

import numpy as np

from ..records import Tolerance
from .records import EquationRecord, EquationTerm
from .spec import EquationModel, ExpectedDefect
from .structured import COUPLING, EVEN, ODD, Parts

_TINY = 1e-300
#: the difference step's relative bound beyond which an equation cannot be resolved: the
#: state map must then be given in closed form (its Jacobian and velocity-product term)
RESOLUTION_LIMIT = 1e-9


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a) / np.maximum(np.abs(b), _TINY)


def _coef(c: float) -> str:
    """A coefficient as a reader wants it: -1.000000, +0.2000000, -3.5e-07."""
    return f"{c:+.6f}" if 1e-3 <= abs(c) < 1e3 else f"{c:+.6e}"


def inertia_unit(row: str, col: str) -> str:
    """Unit of a mass-matrix entry between speeds in ``row`` and ``col`` units."""
    ang = {"rad/s": True, "m/s": False}
    if row in ang and col in ang:
        return {2: "kg m^2", 1: "kg m", 0: "kg"}[ang[row] + ang[col]]
    return "inertia units"


def input_coefficient(values: np.ndarray, inputs: np.ndarray) -> float | None:
    """The median of ``values / inputs`` over the states with a non-zero input, if linear
    (the ratios agree to 1e-6 of their size); None otherwise."""
    ok = np.abs(inputs) > 0.0
    if not np.any(ok):
        return None
    ratios = values[ok] / inputs[ok]
    c = float(np.median(ratios))
    spread = float(np.max(ratios) - np.min(ratios))
    return c if spread <= 1e-6 * max(abs(c), float(np.max(np.abs(ratios)))) + 1e-300 else None


class Attributor:
    """Turns one (model, twin)'s split states into its dynamics records."""

    def __init__(self, system: str, model: EquationModel, twin: str, tolerance: Tolerance,
                 splitter):
        self.system, self.model, self.twin = system, model, twin
        self.tol = float(tolerance.limit)
        self.reason = tolerance.reason
        self.splitter = splitter

    def _gloss(self, i: int) -> str:
        eq = self.model.speeds[i]
        note = self.model.equation_notes.get(eq)
        return f"equation of {eq}" + (f" ({note})" if note else "")

    def dynamics(self, parts: Parts, wall_s: float) -> list[EquationRecord]:
        """One record per equation.

        Its tolerance is the rounding tolerance, or ten times the difference step's stated
        error bound where the state map is differenced and that is larger (the resolution of
        the check, said in the record's note); beyond :data:`RESOLUTION_LIMIT` the equation
        cannot be resolved and the record fails, saying so.
        """
        model = self.model
        res, scale, bound, taus = parts.residual, parts.scale, parts.bound, parts.taus
        out = []
        for i, eq in enumerate(model.speeds):
            rel = _ratio(res[:, i], scale[:, i])
            worst = int(np.argmax(rel))
            brel = float(np.max(_ratio(bound[:, i], scale[:, i])))
            tol, note = self.tol, self.reason
            if 10.0 * brel > tol:
                tol = 10.0 * brel
                note = (f"{self.reason}; raised to {tol:.1e}: ten times the stated error bound "
                        f"of the state map's differences (the check's resolution here)")
            terms = self._terms(parts, i, taus, tol)
            value = max([float(rel[worst])] + [t.relative for t in terms])
            text = self._text(i, terms, float(rel[worst]))
            unresolved = tol > RESOLUTION_LIMIT
            if unresolved:
                text = (f"{self._gloss(i)} cannot be resolved: the state map's differences are "
                        f"bounded only to {brel:.1e} of the terms; give the map's Jacobian and "
                        f"velocity-product term in closed form. {text}")
            out.append(EquationRecord(self.system, model.label, self.twin, eq, "dynamics",
                                      model.units[i], float(np.max(np.abs(res[:, i]))),
                                      float(scale[worst, i]), float(rel[worst]), value, tol,
                                      "largest relative residual of the equation and of its terms",
                                      brel, value <= tol and not unresolved, False, text,
                                      tuple(terms), note, wall_s))
        return out

    def _terms(self, parts: Parts, i: int, taus: np.ndarray, tol: float) -> list[EquationTerm]:
        model, unit = self.model, self.model.units[i]
        out = []
        for key, vals in parts.parts.items():
            vals = vals[:, i]
            rel = _ratio(vals, parts.part_scales[key][:, i])
            k = int(np.argmax(rel))
            kind, name = key
            coef = None
            if kind == "input" and key != COUPLING:
                coef = input_coefficient(vals, taus[:, model.inputs.index(name)])
            flagged = bool(rel[k] > tol)
            worst = (parts.samples[k], float(parts.steps[k])) if flagged else None
            text = self._term_text(i, key, float(np.max(np.abs(vals))), float(rel[k]), coef,
                                   unit, parts.parts[key][k], worst)
            out.append(EquationTerm(kind, name, float(np.max(np.abs(vals))), float(rel[k]), coef,
                                    flagged, text))
        if parts.inertia is not None:
            for j, col in enumerate(model.speeds):
                d = parts.inertia[:, i, j]
                rel = _ratio(d, parts.inertia_scale[:, i, j])
                k = int(np.argmax(rel))
                flagged = bool(rel[k] > tol)
                iu = inertia_unit(model.speed_units[i], model.speed_units[j])
                name = f"M[{model.speeds[i]}, {col}]"
                text = (f"{self._gloss(i)}: the inertia entry {name} differs by "
                        f"{float(d[k]):+.4g} {iu} (MuJoCo's J^T M J minus the model's), "
                        f"{float(rel[k]):.1e} of the entry scale" if flagged else
                        f"{name} agrees ({float(rel[k]):.1e} of the entry scale)")
                out.append(EquationTerm("inertia", name, float(np.max(np.abs(d))), float(rel[k]),
                                        None, flagged, text))
        return out

    def _term_text(self, i, key, value, rel, coef, unit, at_worst, worst) -> str:
        """One sentence; ``at_worst`` the part's values (n,) at the worst state, ``worst`` that
        state and its flow step (None when the term agrees)."""
        kind, name = key
        if worst is None:
            return f"{kind} term {name!r} agrees ({rel:.1e} of its scale)"
        head = f"{self._gloss(i)}: the {kind} term {name!r} differs"
        if kind == "input" and coef is not None:
            return f"{head} by {_coef(coef)} x {name} ({unit} per unit of {name})"
        if key == ODD:
            odd, _ = self.splitter.per_speed(*worst)
            j = int(np.argmax(np.abs(odd[i])))
            return (f"{head} by up to {value:.4g} {unit} ({rel:.1e} of its scale); at the worst "
                    f"state it is {_coef(odd[i, j])} x {self.model.speeds[j]} ({unit} per "
                    f"{self.model.speed_units[j]})")
        if key == EVEN:
            _, even = self.splitter.per_speed(*worst)
            total = at_worst[i]
            own = even[i]
            j = int(np.argmax(np.abs(own)))
            cross = total - own.sum()
            where = (f"in {self.model.speeds[j]}^2 (centrifugal)" if abs(own[j]) >= abs(cross)
                     else "in products of two speeds (Coriolis)")
            return (f"{head} by up to {value:.4g} {unit} ({rel:.1e} of its scale), largest "
                    f"{where}")
        return f"{head} by up to {value:.4g} {unit} ({rel:.1e} of its scale)"

    def _text(self, i, terms, rel) -> str:
        flagged = [t.text for t in terms if t.flagged]
        if flagged:
            return "; ".join(flagged)
        return f"{self._gloss(i)} agrees: largest residual {rel:.1e} of its terms' scale"


def expected_match(model: EquationModel, records: list[EquationRecord]) -> list[EquationRecord]:
    """A deliberately wrong model's records, judged by whether the check named its defect.

    A record of an equation the defect is expected in gets as ``value`` the largest error
    of the expected coefficients (0 where the expected term has none), infinite when a
    flagged term there is not expected or an expected one is flagged nowhere; its tolerance
    is the defect's coefficient tolerance.  The model's other records are judged as any
    (a term flagged there is unexpected).  All are marked ``expected_defect``.
    """
    from dataclasses import replace
    defect: ExpectedDefect = model.expected
    flagged = {(r.equation, t.kind, t.name): t for r in records for t in r.flagged}
    missing, errors = set(), {}
    for e in defect.terms:
        hits = [k for k in flagged if k[0] == e.equation and k[1] == e.kind
                and (e.name == "*" or k[2] == e.name)]
        if not hits:
            missing.add(e.equation)
        for k in hits:
            c = flagged[k].coefficient
            err = 0.0 if e.coefficient is None else (
                float("inf") if c is None else abs(c - e.coefficient))
            errors[k] = max(errors.get(k, 0.0), err)
    expected_here = {e.equation for e in defect.terms}
    tol = float(defect.coefficient_tolerance.limit)
    out = []
    for r in records:
        if r.equation not in expected_here:
            out.append(replace(r, expected_defect=True))
            continue
        wrong = [k for k in flagged if k[0] == r.equation and k not in errors]
        mine = [v for k, v in errors.items() if k[0] == r.equation]
        value = float("inf") if (wrong or r.equation in missing) else max(mine, default=0.0)
        named = "named as expected" if value <= tol else "NOT named as expected"
        out.append(replace(r, value=value, tolerance=tol, passed=value <= tol,
                           expected_defect=True, defect_here=True,
                           text=f"{r.text}. Deliberately wrong model, defect {named}: {defect.reason}",
                           judged="error of the expected defect's coefficient",
                           note=defect.coefficient_tolerance.reason))
    return out
