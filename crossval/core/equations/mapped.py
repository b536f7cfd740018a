"""The MuJoCo states a model's states map to, as arrays, and MuJoCo's terms over them.

A state map writes a few ``MjData`` fields (``qpos``, ``qvel``, ``ctrl``...).  The check keeps
what it wrote at many states as one row per state (:class:`Mapped`): the time and the fields of
:data:`NAMES`, flattened.  The rows come from the twin's ``put_many`` where it has
one, else from ``put`` state by state.  MuJoCo's inertia and forces are then computed once per
distinct row (:class:`Terms`): states that differ only in speeds and inputs reuse the position
stages, and the models of one family that map to the same MuJoCo state, bit for bit, reuse
everything (:class:`Shared`).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: the fields a state map may write, besides ``time`` (those MuJoCo's position, velocity and
#: actuation stages read)
NAMES = ("qpos", "qvel", "act", "ctrl", "qfrc_applied", "xfrc_applied", "mocap_pos",
         "mocap_quat", "eq_active", "userdata", "plugin_state")


def fields_of(d: mujoco.MjData) -> dict[str, np.ndarray]:
    """The data's non-empty input fields, flattened views (written through)."""
    out = {}
    for name in NAMES:
        a = getattr(d, name, None)
        if a is not None and a.size:
            out[name] = a.reshape(-1)
    return out


class Inputs:
    """Restores the inputs of an ``MjData`` to their values after ``mj_resetData`` (the fields of
    :data:`NAMES` and ``time``). Clearing the whole data (``mj_resetData``) costs as much as a
    model's size (12 us for the butterfly's 3,862 geoms); this costs a few array copies."""

    def __init__(self, m: mujoco.MjModel, d: mujoco.MjData):
        mujoco.mj_resetData(m, d)
        self.d = d
        self.views = fields_of(d)
        self.defaults = {k: v.copy() for k, v in self.views.items()}

    def reset(self) -> None:
        self.d.time = 0.0
        for name, view in self.views.items():
            view[...] = self.defaults[name]


@dataclass
class Mapped:
    """What a map wrote at K states: ``time`` (K,) and each field (K, size)."""

    time: np.ndarray
    fields: dict[str, np.ndarray]

    def rows(self) -> np.ndarray:
        """Every state as one row of floats (K, W): equal rows are the same MuJoCo state."""
        return np.column_stack([self.time] + [np.asarray(v, float) for v in self.fields.values()])

    def take(self, index) -> "Mapped":
        return Mapped(self.time[index], {k: v[index] for k, v in self.fields.items()})

    def write(self, k: int, views: dict[str, np.ndarray], d: mujoco.MjData) -> None:
        """State ``k`` into ``d`` (``views``: ``d``'s flattened fields)."""
        d.time = float(self.time[k])
        for name, v in self.fields.items():
            views[name][:] = v[k]


def from_put(inputs: Inputs, put, m, T, X, TAU) -> Mapped:
    """The map ``put(m, d, t, x, tau)`` at every row, state by state, from reset inputs."""
    d = inputs.d
    K = len(T)
    fields = {k: np.empty((K, v.size), v.dtype) for k, v in inputs.views.items()}
    time = np.empty(K)
    pairs = [(fields[k], v) for k, v in inputs.views.items()]
    for k in range(K):
        inputs.reset()
        d.time = float(T[k])
        put(m, d, float(T[k]), X[k], TAU[k])
        time[k] = d.time
        for out, view in pairs:
            out[k] = view
    return Mapped(time, fields)


def from_many(inputs: Inputs, got: dict, T, where: str) -> Mapped:
    """The arrays a ``put_many`` returned, the fields it left out at their reset values."""
    K = len(T)
    unknown = set(got) - set(inputs.views) - {"time"}
    if unknown:
        raise ValueError(f"{where}: put_many returned fields {sorted(unknown)}, which the check "
                         f"does not know or the model does not have ({', '.join(inputs.views)})")
    fields = {}
    for name, default in inputs.defaults.items():
        if name in got:
            a = np.asarray(got[name], default.dtype)
            if a.shape != (K, default.size):
                raise ValueError(f"{where}: put_many's {name} has shape {a.shape}, "
                                 f"not {(K, default.size)}")
            fields[name] = a
        else:
            fields[name] = np.broadcast_to(default, (K, default.size))
    time = np.asarray(got.get("time", T), float).reshape(K)
    return Mapped(time, fields)


class Shared:
    """MuJoCo's results shared by the models of one family checked against one twin: each
    block of mapped rows computed so far, with its results. A new block's rows equal to a known
    block's (the formulations of one mechanism, drawn at the same physical states, map to the
    same MuJoCo states bit for bit) are taken from it."""

    def __init__(self):
        #: per kind, each block's rows (their bits, :func:`_bits`) and results
        self.blocks: dict[str, list[tuple[np.ndarray, tuple]]] = {}


def lookup(shared: Shared | None, kind: str, rows: np.ndarray, compute, empty: tuple) -> tuple:
    """``compute(index)`` (a tuple of arrays with one row per index) at the rows no earlier
    block of ``shared`` holds, the others copied; the block is then kept for later ones."""
    K = len(rows)
    todo = np.ones(K, bool)
    out = tuple(np.empty((K,) + e.shape[1:], e.dtype) for e in empty)
    words = _bits(rows)                 # bit for bit: -0.0 is not 0.0
    for known, results in (shared.blocks.get(kind, []) if shared is not None else []):
        n = min(len(known), K)
        if n == 0 or known.shape[1] != words.shape[1]:
            continue
        same = np.all(known[:n] == words[:n], axis=1) & todo[:n]
        hit = np.flatnonzero(same)
        for o, r in zip(out, results):
            o[hit] = r[hit]
        todo[hit] = False
        if not todo.any():
            break
    index = np.flatnonzero(todo)
    if len(index):
        for o, r in zip(out, compute(index)):
            o[index] = r
    if shared is not None:
        shared.blocks.setdefault(kind, []).append((words, out))
    return out


def _bits(a: np.ndarray) -> np.ndarray:
    """The bits of each row of ``a`` (2-D) as unsigned words (8-byte words for float64 rows),
    for comparisons bit for bit."""
    a = np.ascontiguousarray(a)
    a = a.reshape(a.shape[0], int(np.prod(a.shape[1:], dtype=int)))
    word = np.uint64 if a.dtype.itemsize == 8 else np.uint8
    return a.view(word)                  # the last axis reinterpreted: (K, words), K may be 0


class Terms:
    """MuJoCo's joint-space inertia and forces at mapped states, by its own pipeline stages
    without collision or constraints (kinematics, com, tendons, ``mj_makeM``, transmission,
    ``mj_fwdVelocity``, ``mj_fwdActuation``): those do not change them."""

    def __init__(self, m: mujoco.MjModel, path):
        self.m, self.path = m, path
        self.d = mujoco.MjData(m)
        mujoco.mj_resetData(m, self.d)
        self.views = fields_of(self.d)

    def at(self, mapped: Mapped, shared: Shared | None = None):
        """``(M, bias, passive, actuator)``, (K, nv, nv) and (K, nv) x 3; ``passive`` includes
        ``qfrc_applied`` (a map's applied generalized force is a passive load)."""
        if "xfrc_applied" in mapped.fields and np.any(mapped.fields["xfrc_applied"]):
            raise ValueError(f"{self.path}: the state map set xfrc_applied; put applied "
                             "forces into the model's equations, not into the map")
        nv = self.m.nv
        empty = (np.empty((0, nv, nv)),) + (np.empty((0, nv)),) * 3
        return lookup(shared, "forces", mapped.rows(), lambda index: self._compute(mapped, index),
                      empty)

    def _compute(self, mapped: Mapped, index: np.ndarray):
        m, d, views = self.m, self.d, self.views
        nv = m.nv
        M = np.empty((len(index), nv, nv))
        bias, passive, actuator = (np.empty((len(index), nv)) for _ in range(3))
        position = np.column_stack([mapped.time[index]] + [
            np.asarray(mapped.fields[k][index], float) for k in ("qpos", "mocap_pos", "mocap_quat")
            if k in mapped.fields])
        bits = _bits(position)
        moved = np.r_[True, np.any(bits[1:] != bits[:-1], axis=1)]
        # the fields that differ among the rows (bit for bit) are written at each, the others
        # once; so are those MuJoCo's stages or callbacks may change (user and plugin state)
        varying = [k for k, v in mapped.fields.items()
                   if k in ("userdata", "plugin_state")
                   or (len(index) and np.any(_bits(v[index]) != _bits(v[index[:1]])))]
        if len(index):
            mapped.write(index[0], views, d)
        pairs = [(views[k], mapped.fields[k]) for k in varying]
        full = np.zeros((nv, nv))
        for i, k in enumerate(index):
            d.time = float(mapped.time[k])
            for view, values in pairs:
                view[:] = values[k]
            if moved[i]:
                mujoco.mj_kinematics(m, d)
                mujoco.mj_comPos(m, d)
                mujoco.mj_tendon(m, d)
                mujoco.mj_makeM(m, d)
                mujoco.mj_transmission(m, d)
                mujoco.mj_fullM(m, d, full)
            mujoco.mj_fwdVelocity(m, d)
            mujoco.mj_fwdActuation(m, d)
            M[i] = full
            bias[i] = d.qfrc_bias
            actuator[i] = d.qfrc_actuator
            np.add(d.qfrc_passive, d.qfrc_applied, out=passive[i])
        return M, bias, passive, actuator
