"""How a :class:`~crossval.api.ModelSystem`'s scenario law feeds its model and its twin: by name.

A law's channels are matched to the model's input names by name, never by position, and
each drives the one actuator ``ModelSystem.inputs`` maps it to (two channels on one actuator
are refused).  A model input ``dX/dt`` (``input_rates="supplied"``) drives no actuator: it is
the rate of channel ``X``, computed from the law itself (:func:`crossval.core.signals.
held_rates`).  Every mismatch is refused before any run, with both lists named.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .core.errors import UsageError
from .core.signals import held_rates, held_samples

RATE = re.compile(r"^d(?P<name>.+)/dt$")


def rate_of(name: str) -> str | None:
    """``"Omega"`` for ``"dOmega/dt"``, else None."""
    m = RATE.match(name)
    return m["name"] if m else None


def check_wiring(system: str, model_inputs: Sequence[str], inputs: Mapping[str, str]) -> None:
    """Refuse, at registration, a map of channels to actuators that cannot feed the model."""
    unknown = [c for c in inputs if c not in model_inputs]
    if unknown:
        raise ValueError(f"{system}: inputs maps {unknown} to actuators, but the model's inputs "
                         f"are {list(model_inputs)}")
    actuators = list(inputs.values())
    twice = sorted({a for a in actuators if actuators.count(a) > 1})
    if twice:
        raise ValueError(f"{system}: actuator {twice[0]!r} is given two channels "
                         f"({[c for c, a in inputs.items() if a == twice[0]]}): each actuator "
                         "takes exactly one")
    for name in model_inputs:
        if name not in inputs and rate_of(name) not in inputs:
            raise ValueError(f"{system}: model input {name!r} drives no actuator and is not the "
                             f"rate dX/dt of a channel that does (inputs maps {list(inputs)})")


@dataclass(frozen=True)
class Wiring:
    """A scenario law's channels against the model's inputs: where each model input comes from."""

    law_names: tuple[str, ...]
    model_names: tuple[str, ...]
    #: per model input: (law channel index, whether it is that channel's rate)
    sources: tuple[tuple[int, bool], ...]

    @property
    def needs_rates(self) -> bool:
        return any(rate for _, rate in self.sources)

    def model_inputs(self, values: np.ndarray, rates: np.ndarray | None = None) -> np.ndarray:
        """The model's inputs ``(n, model inputs)`` from the law's ``(n, channels)`` values
        (and rates)."""
        values = np.atleast_2d(np.asarray(values, float))
        out = np.empty((len(values), len(self.sources)))
        for j, (i, rate) in enumerate(self.sources):
            out[:, j] = (rates if rate else values)[:, i]
        return out

    def held(self, law, n: int) -> np.ndarray:
        """The model's held inputs of an open-loop law's ``n`` periods."""
        values = held_samples(law, n)
        return self.model_inputs(values, held_rates(law, n) if self.needs_rates else None)


def wiring(system: str, model_inputs: Sequence[str], inputs: Mapping[str, str], law,
           where: str) -> Wiring:
    """The law's wiring into the model, or a UsageError naming both lists (before any run)."""
    names = tuple(law.names)
    plain = [m for m in model_inputs if rate_of(m) is None or m in inputs]
    extra = [c for c in names if c not in plain]
    missing = [m for m in plain if m not in names]
    if extra or missing:
        raise UsageError(f"{system}/{where}: the law's channels {list(names)} do not match the "
                         f"model's inputs {list(plain)} (by name: "
                         + ", ".join(([f"unknown {extra}"] if extra else [])
                                     + ([f"missing {missing}"] if missing else [])) + ")")
    sources = []
    for m in model_inputs:
        if m in names:
            sources.append((names.index(m), False))
        else:
            sources.append((names.index(rate_of(m)), True))
    w = Wiring(names, tuple(model_inputs), tuple(sources))
    if w.needs_rates:
        try:
            held_rates(law, 1)
        except ValueError as exc:
            raise UsageError(f"{system}/{where}: the model needs its inputs' rates, and {exc}") from None
    return w


def check_observers(system, model, path, params) -> None:
    """Refuse a mis-wired system before any run: every tolerance needs its observable on both
    sides, with one shape (observe_model at the first scenario's initial state, observe_mujoco
    at the model's reference configuration; to_mujoco is left to the sides, where the
    workers, the budget and Ctrl-C govern it)."""
    import mujoco

    from .core.errors import ModelError
    if not system.scenario_list:
        return
    sc = system.scenario_list[0]
    x0 = system.initial_state(sc)
    u0 = np.zeros(len(system.model.input_names))
    p = np.asarray(params, float)
    from .core.budget import side_clock
    with side_clock(f"{system.name}: its observers, checked at load"), \
            np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")          # only names and shapes are read here
        seen = dict(system.observe_model(0.0, x0, u0, p))
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        twin = dict(system.observe_mujoco(model, data))
    for obs in system.tolerances:
        for side, values in (("observe_model", seen), ("observe_mujoco", twin)):
            if obs not in values:
                raise ModelError(path, f"{system.name}: a tolerance is given for {obs!r}, but "
                                 f"{side} returns {sorted(values)}")
        a, b = np.shape(seen[obs]), np.shape(twin[obs])
        if a != b:
            raise ModelError(path, f"{system.name}: observable {obs!r} has shape {a} from "
                             f"observe_model and {b} from observe_mujoco")
