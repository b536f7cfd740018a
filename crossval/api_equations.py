"""The equation-level check of a :class:`~crossval.api.ModelSystem`, from the maps it already has.

A user's model gets the check with no line more of code: the analytic model is the user's
``MechanicsModel`` (its right-hand side; its mass matrix where Kane's or Lagrange's method
gives one), the state map is the user's ``to_mujoco`` with the inputs written to their
actuators, and the Jacobian and the velocity-product term of the map are taken by
differences (:mod:`crossval.core.equations.stencil`), or from the system's
``state_map_jacobian`` and ``state_map_drift`` where the user gives them (checked against
those differences: a closed form is exact to rounding, the differences to about 1e-12 of
the terms, and far fewer calls of ``to_mujoco``).  A generated model's right-hand side and
mass matrix run on arrays of states (:mod:`analytic.mechanics_rows`), and so do the maps
where the user gives their many-state forms (``to_mujoco_many``...): speed-ups only, each
compared with its one-state form.  The states:

* configurations (and times) the scenarios' analytic runs visit, so that whatever
  constraints the coordinates carry (unit quaternions, say) hold;
* speeds and inputs drawn uniformly in the range those runs span, widened on each side by
  its width (at least 1 in their units): independent speeds and inputs are free at any
  configuration;
* plus states along each run.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path

import mujoco
import numpy as np

from .core.equations import EquationModel, EquationSpec, Sample, TwinMap, evenly
from .core.equations.mapped import fields_of
from .core.errors import ModelError
from .core.mjcf import load_model

BOX = ("configurations (and times) the scenarios' analytic runs visit; speeds and inputs "
       "uniform in the range those runs span, widened on each side by its width (at least 1 "
       "in their units): independent speeds and inputs are free at any configuration")


def _inputs(ref, names) -> np.ndarray:
    """(N, n_inputs) held inputs at the run's samples (the last sample keeps the last value)."""
    n = len(ref.time)
    out = np.zeros((n, len(names)))
    for j, name in enumerate(names):
        v = np.asarray(ref.inputs.get(name, ()), float)
        if v.size:
            out[:len(v), j] = v
            out[len(v):, j] = v[-1]
    return out


def _widened(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = values.min(axis=0), values.max(axis=0)
    w = np.maximum(hi - lo, 1.0)
    return lo - w, hi + w


class _Box:
    """Configurations from the runs, speeds and inputs in their widened ranges."""

    def __init__(self, refs, n_q: int, names):
        rows = [(t, x, u) for ref in refs.values()
                for t, x, u in zip(ref.time, ref["state"], _inputs(ref, names))]
        self.times = np.array([r[0] for r in rows])
        self.states = np.array([r[1] for r in rows])
        taus = np.array([r[2] for r in rows]).reshape(len(rows), len(names))
        self.n_q = n_q
        self.u_lo, self.u_hi = _widened(self.states[:, n_q:])
        self.t_lo, self.t_hi = (_widened(taus) if len(names) else (np.zeros(0), np.zeros(0)))

    def draw(self, rng: np.random.Generator) -> Sample:
        k = int(rng.integers(len(self.states)))
        x = self.states[k].copy()
        x[self.n_q:] = rng.uniform(self.u_lo, self.u_hi)
        return Sample(float(self.times[k]), x, rng.uniform(self.t_lo, self.t_hi))


def _along(names, ref, n: int) -> list[Sample]:
    taus = _inputs(ref, names)
    states = ref["state"]
    return [Sample(float(ref.time[i]), np.array(states[i], float), taus[i])
            for i in evenly(len(states), n)]


def _put(system, p, actuators, columns, model, data, t, x, tau) -> None:
    system.to_mujoco(model, data, t, x, tau, p)
    data.ctrl[actuators] = tau[columns]


def _put_many(system, p, actuators, columns, path, sizes, model, T, X, TAU) -> dict:
    """``to_mujoco_many``'s fields, each checked (a one-line error naming the field), with the
    driven actuators' controls written as ``_put`` writes them."""
    fields = dict(system.to_mujoco_many(model, T, X, TAU, p))
    for name, value in fields.items():
        want = (len(T),) if name == "time" else (len(T), sizes.get(name, -1))
        if name != "time" and name not in sizes:
            raise ModelError(path, f"{system.name}: to_mujoco_many returned {name!r}, not an "
                             f"MjData field the map may write ({', '.join(sorted(sizes))})")
        if np.shape(value) != want:
            raise ModelError(path, f"{system.name}: to_mujoco_many returned {name} of shape "
                             f"{np.shape(value)}, expected {want}")
    if model.nu:
        ctrl = np.array(fields.get("ctrl", np.zeros((len(T), model.nu))), float)
        ctrl[:, actuators] = TAU[:, columns]
        fields["ctrl"] = ctrl
    return fields


def _shaped(system, path, field_name: str, value, shape: tuple, t, x) -> np.ndarray:
    """A user's closed form as a finite array of ``shape``, or a ModelError naming the field
    (and the first state where it is not finite: ``t`` (N,), ``x`` (N, n_x) for a many-state
    form)."""
    out = np.asarray(value, float)
    if out.shape != shape:
        raise ModelError(path, f"{system.name}: {field_name} returned shape {out.shape}, "
                         f"expected {shape} (nv of the MJCF, and the model's independent speeds)")
    if not np.all(np.isfinite(out)):
        if np.ndim(t):
            k = int(np.argmax(~np.all(np.isfinite(out.reshape(len(t), -1)), axis=1)))
            t, x = t[k], x[k]
        raise ModelError(path, f"{system.name}: {field_name} returned a non-finite value at "
                         f"t = {t:g} s, x = {np.round(np.asarray(x, float), 6).tolist()}")
    return out


def _jacobian(system, p, m, path, t, x, tau) -> np.ndarray:
    return _shaped(system, path, "state_map_jacobian", system.state_map_jacobian(m, t, x, tau, p),
                   (m.nv, len(system.model.state_names) - system.model.n_q), t, x)


def _jacobian_many(system, p, m, path, T, X, TAU) -> np.ndarray:
    n = len(system.model.state_names) - system.model.n_q
    return _shaped(system, path, "state_map_jacobian_many",
                   system.state_map_jacobian_many(m, T, X, TAU, p), (len(T), m.nv, n), T, X)


def _drift_many(system, p, m, path, input_rates, T, X, TAU, XDOT) -> np.ndarray:
    UDOT = (np.array([input_rates(tau) for tau in TAU]).reshape(TAU.shape)
            if input_rates is not None else np.zeros_like(TAU))
    return _shaped(system, path, "state_map_drift_many",
                   system.state_map_drift_many(m, T, X, TAU, p, XDOT, UDOT), (len(T), m.nv),
                   T, X)


def _drift(system, p, m, path, input_rates, t, x, tau, xdot) -> np.ndarray:
    udot = input_rates(tau) if input_rates is not None else np.zeros(len(tau))
    return _shaped(system, path, "state_map_drift",
                   system.state_map_drift(m, t, x, tau, p, xdot, udot), (m.nv,), t, x)


def _many(form, p, T, X, TAU) -> np.ndarray:
    return form(T, X, TAU, p)


def spec(system, params, mjcfs, refs) -> EquationSpec | None:
    """The check of ``system`` (a ModelSystem), or None with no runs to take states from."""
    model = system.model
    if model.n_q is None or not refs:
        return None
    p = np.asarray(params, float)
    names = model.input_names
    speeds = model.state_names[model.n_q:]
    units = tuple(system.units.get(s, "") for s in speeds)
    from .api_inputs import rate_of
    pairs = [(names.index(rate_of(n)), j) for j, n in enumerate(names)
             if rate_of(n) is not None and rate_of(n) in names]

    def input_flow(tau):
        out = np.zeros(len(names))
        for i, j in pairs:
            out[i] = tau[j]
        return out
    twins = []
    for i, path in enumerate(mjcfs):
        m = load_model(path)                 # the model the probe and to_mujoco see
        driven = [j for j, c in enumerate(names) if c in system.inputs]   # not the rate inputs
        acts = [m.actuator(system.inputs[names[j]]).id for j in driven]
        devices = tuple(m.actuator(a).name for a in range(m.nu) if a not in acts)
        label = "mujoco" if i == 0 else f"mujoco_{Path(path).stem}"
        jac = (partial(_jacobian, system, p, m, Path(path))
               if system.state_map_jacobian is not None else None)
        drift = (partial(_drift, system, p, m, Path(path), input_flow if pairs else None)
                 if system.state_map_drift is not None else None)
        many = {}
        if system.to_mujoco_many is not None:
            # the fields the check can take (the model's non-empty ones)
            sizes = {k: v.size for k, v in fields_of(mujoco.MjData(m)).items()}
            many["put_many"] = partial(_put_many, system, p, acts, driven, Path(path), sizes)
        if system.state_map_jacobian_many is not None:
            many["jacobian_many"] = partial(_jacobian_many, system, p, m, Path(path))
        if system.state_map_drift_many is not None:
            many["drift_many"] = partial(_drift_many, system, p, m, Path(path),
                                         input_flow if pairs else None)
        twins.append(TwinMap(label, Path(path), partial(_put, system, p, acts, driven),
                             jacobian=jac, drift=drift, devices=devices, **many))
    box = _Box(refs, model.n_q, names)
    mass = (lambda t, x, tau: model.mass_matrix(t, x, tau, p)) if model.has_mass_matrix else None
    from analytic.mechanics_rows import many_forms
    forms = many_forms(model)                # a generated model's code over arrays: a speed-up
    rhs_many = partial(_many, forms.rhs, p) if forms is not None else None
    mass_many = (partial(_many, forms.mass, p) if forms is not None and forms.mass is not None
                 and mass is not None else None)
    em = EquationModel("analytic", speeds, units, tuple(range(model.n_q, len(model.state_names))),
                       names, lambda t, x, tau: model.rhs(t, x, tau, p), tuple(twins), box.draw,
                       partial(_along, names), mass_matrix=mass,
                       description=f"{system.name}'s analytic model",
                       input_flow=input_flow if pairs else None, rhs_many=rhs_many,
                       mass_matrix_many=mass_many)
    return EquationSpec((em,), BOX)
