"""Loading MJCF files and reading named components, failing loudly.

The MJCF file is the single source of physical parameters. These helpers load
it with plain :func:`mujoco.MjModel.from_xml_path` (nothing is patched after
loading) and turn every problem into a :class:`~crossval.core.errors.ModelError`
that names the file.
"""
from __future__ import annotations

import copy
import hashlib
import math

import os
import stat
from pathlib import Path

import mujoco
import numpy as np

from .errors import ModelError, SimulationError
from .modelcheck import _STATE

_OBJ = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "equality": mujoco.mjtObj.mjOBJ_EQUALITY,
    "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
}


#: set to "1" (``--allow-outside-files``) to let includes and assets resolve outside the
#: model file's folder; an environment variable, so that worker processes inherit it
ALLOW_OUTSIDE = "CROSSVAL_ALLOW_OUTSIDE_FILES"


def load_model(path: str | Path) -> mujoco.MjModel:
    """Compile an MJCF file with every check of :mod:`.modelfile` and :mod:`.modelcheck`.

    A missing, unreadable or empty file, an include or asset outside the model's
    folder, an XML/compile error, a MuJoCo compile warning and a NaN or inf in
    the compiled model each raise a one-line ModelError naming the file and field.
    """
    from .modelcheck import load_model as checked
    allow = os.environ.get(ALLOW_OUTSIDE) == "1"
    key = _memo_key(path, allow)
    if key is None:
        return checked(path, allow_outside=allow)
    if key not in _LOADED:
        if len(_LOADED) >= _MEMO_SIZE:
            _LOADED.pop(next(iter(_LOADED)))
        _LOADED[key] = checked(path, allow_outside=allow)
    return copy.copy(_LOADED[key])          # a private copy: callers may edit theirs


#: checked models by :func:`_memo_key`, oldest first (one process; forked workers inherit it)
_LOADED: dict[tuple, mujoco.MjModel] = {}
_MEMO_SIZE = 32


def _memo_key(path: str | Path, allow_outside: bool) -> tuple | None:
    """``(resolved path, SHA-256 of the bytes, allow_outside)`` of a file that names no other file.

    The compiled model of such a file depends on its bytes alone, so the same
    key means the same model.  A file with an ``<include>``, mesh, texture or
    any other ``file=`` reference (or one that cannot be read) gets ``None``:
    it is compiled and checked afresh every time.
    """
    try:
        p = Path(path).resolve()
        if not stat.S_ISREG(os.stat(p).st_mode):      # a FIFO is never opened: it could block
            return None
        data = p.read_bytes()
    except (OSError, ValueError):
        return None
    if b"file=" in data or b"<include" in data:
        return None
    return (str(p), hashlib.sha256(data).hexdigest(), allow_outside, mujoco.__version__)


def require(model: mujoco.MjModel, path: str | Path, **names: tuple[str, ...]) -> dict[str, int]:
    """Look up required named components; report *all* that are missing at once.

    ``require(model, path, body=("shell", "pendulum"), actuator=("pendulum_motor",))``
    returns ``{"shell": id, "pendulum": id, "pendulum_motor": id}``.
    """
    ids: dict[str, int] = {}
    missing: list[str] = []
    for kind, wanted in names.items():
        for name in wanted:
            i = mujoco.mj_name2id(model, _OBJ[kind], name)
            if i < 0:
                missing.append(f"{kind} '{name}'")
            else:
                ids[name] = i
    if missing:
        raise ModelError(path, "missing required " + ", ".join(missing))
    return ids


def positive(path: str | Path, what: str, value: float) -> float:
    """Return ``value`` if finite and > 0, else raise ModelError naming ``what``."""
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ModelError(path, f"non-physical {what} = {value!r} (must be > 0)")
    return value


def nonnegative(path: str | Path, what: str, value: float) -> float:
    """Return ``value`` if finite and >= 0, else raise ModelError naming ``what``."""
    value = float(value)
    if not np.isfinite(value) or value < 0.0:
        raise ModelError(path, f"non-physical {what} = {value!r} (must be >= 0)")
    return value


def inertia_about_axis(model: mujoco.MjModel, body: int, axis_body: np.ndarray) -> float:
    """Moment of inertia of ``body`` about its COM, around a unit axis in the body frame."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[body])
    rot = rot.reshape(3, 3)              # inertial frame -> body frame
    a = rot.T @ (np.asarray(axis_body, float) / np.linalg.norm(axis_body))
    return float(a @ (model.body_inertia[body] * a))


_WARNINGS = tuple((name, int(w)) for name, w in mujoco.mjtWarning.__members__.items()
                  if w != mujoco.mjtWarning.mjNWARNING)
#: the MjData arrays :func:`check_data` requires finite (those of modelcheck.check_finite_data)
_FINITE = _STATE


def check_data(model: mujoco.MjModel, data: mujoco.MjData, path: str | Path) -> None:
    """Raise SimulationError on any MuJoCo warning or non-finite state.

    MuJoCo's warning counters are cumulative, so calling this once after a run
    catches every warning of the run; call it more often to stop early.  The
    common case (no warning, everything finite) costs a few microseconds: one
    pass over the warning counters and one finite test of a sum per array (a
    sum is finite unless an entry is not, or it overflows; either way the full
    check below then names what it finds).
    """
    warned = [(name, i) for name, i in _WARNINGS if data.warning[i].number]
    if not warned and all(math.isfinite(getattr(data, f).sum()) for f in _FINITE):
        return
    problems = [f"{name} x{data.warning[i].number} (info {data.warning[i].lastinfo})"
                for name, i in warned]
    if problems:
        raise SimulationError(path, f"MuJoCo warning at t={data.time:.6g} s: " + "; ".join(problems))
    if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        raise SimulationError(path, f"state became non-finite (NaN/inf) at t={data.time:.6g} s")
    from .modelcheck import check_finite_data
    check_finite_data(model, data, path)


def contact_timeconst(solref, solimp) -> float:
    """The time constant [s] of a soft constraint with MuJoCo's ``solref`` and ``solimp``.

    Positive ``solref = (timeconst, dampratio)`` gives it directly; a negative
    ``solref = (-stiffness, -damping)`` (direct stiffness and damping, which
    ``refsafe`` does not clamp) is converted through MuJoCo's damping rule
    ``b = 2 / (dmax timeconst)``, i.e. ``timeconst = 2 / (dmax b)``.
    """
    ref, imp = np.asarray(solref, float), np.asarray(solimp, float)
    if ref[0] > 0:
        return float(ref[0])
    dmax = imp[1]
    return float(2.0 / (dmax * -ref[1])) if ref[1] < 0 else float("inf")


def require_contact_timeconst(model: mujoco.MjModel, path, geoms: list[int], minimum: float,
                              reason: str) -> None:
    """OutsideAnalyticModel when a contact of ``geoms`` (pairs or geom defaults) is stiffer than
    ``minimum`` [s]: below it the twin's contact cannot give the accuracy the system's figures
    need (the same diagnosis for every system; each states its own ``minimum`` and ``reason``).
    """
    from .errors import OutsideAnalyticModel
    found = []
    for p in range(model.npair):
        if model.pair_geom1[p] in geoms or model.pair_geom2[p] in geoms:
            found.append((f"contact pair #{p}", model.pair_solref[p], model.pair_solimp[p]))
    if not found:
        found = [(f"geom '{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or g}'",
                  model.geom_solref[g], model.geom_solimp[g]) for g in geoms]
    refsafe = not model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_REFSAFE)
    dt = model.opt.timestep
    for what, ref, imp in found:
        tc = contact_timeconst(ref, imp)
        if refsafe and ref[0] > 0 and tc < 2 * dt * (1 - 1e-9):
            raise OutsideAnalyticModel(path, f"{what}: contact time constant {tc:.3g} s is below "
                                       f"2 timesteps ({2 * dt:.3g} s), which MuJoCo's refsafe "
                                       "silently runs instead: the file does not state the model "
                                       "that runs")
        if tc < minimum * (1 - 1e-9):
            raise OutsideAnalyticModel(path, f"{what}: contact time constant {tc:.3g} s is below "
                                       f"{minimum:.3g} s ({reason})")


def _xml_precision_setter():
    """MuJoCo's XML writer prints 6 significant digits; its library exports a (private) setter."""
    import ctypes
    import glob
    lib_dir = os.path.dirname(mujoco.__file__)
    for name in sorted(glob.glob(os.path.join(lib_dir, "libmujoco.so*"))) + \
            sorted(glob.glob(os.path.join(lib_dir, "libmujoco*.dylib"))):
        try:
            lib = ctypes.CDLL(name)
            get, put = lib._mjPRIVATE__get_xml_precision, lib._mjPRIVATE__set_xml_precision
        except (OSError, AttributeError):
            continue
        get.restype, put.argtypes = ctypes.c_int, [ctypes.c_int]
        return get, put
    return None


_ROUND_TRIP = ("body_mass", "body_inertia", "body_ipos", "body_pos", "geom_size", "geom_pos",
               "geom_friction", "geom_solref", "dof_damping", "actuator_gear", "actuator_biasprm",
               "eq_data", "pair_solref", "pair_friction", "jnt_axis")


def spec_to_xml(spec: mujoco.MjSpec, where: str = "variant") -> str:
    """``spec.to_xml()`` at full (17-digit) precision, checked by a round trip.

    MuJoCo writes 6 significant digits by default, which moves a swept value
    (1.2857142857 kg becomes 1.28571 kg) and breaks geometry built to 1e-9 m.
    The written text is compiled again and compared with the spec's own compiled
    model; a difference raises ModelError instead of writing a model that is not
    the one described.
    """
    setter = _xml_precision_setter()
    if setter is not None:
        get, put = setter
        previous = get()
        put(17)
    try:
        xml = spec.to_xml()
    finally:
        if setter is not None:
            put(previous)
    want = spec.compile()
    try:
        got = mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:            # a value the writer's text does not carry back
        raise ModelError(None, f"{where}: MuJoCo cannot compile the XML its writer made of it "
                               f"({' '.join(str(exc).split())})") from None
    for field in _ROUND_TRIP:
        a, b = getattr(want, field), getattr(got, field)
        if a.shape != b.shape or not np.array_equal(a, b):
            raise ModelError(None, f"{where}: MuJoCo's XML writer does not reproduce {field} "
                             "(its precision could not be raised on this MuJoCo build)")
    if want.opt.timestep != got.opt.timestep:
        raise ModelError(None, f"{where}: MuJoCo's XML writer does not reproduce the timestep")
    return xml
