"""Checks that keep a bad compiled model or a broken run from being taken for a result.

* :func:`check_finite_model` -- every floating-point number of the compiled
  model is finite, except the one-sided bounds listed in :data:`INF_BOUNDS`.
  MuJoCo accepts ``solref="nan -4000"`` with only a printed warning, and the
  NaN then freezes the model without a simulation warning (measured with
  MuJoCo 4.1: qacc stays 0, efc_force is NaN). Some NaNs never reach the
  compiled model -- pair ``friction="nan 1"`` compiles as the default 1 --
  so :func:`load_model` also turns MuJoCo's compile-time warning into an error.
* :func:`check_plausible` -- lengths, masses and inertias within :data:`PLAUSIBLE`.
* :func:`check_finite_data` -- NaN/inf in the simulation state.
* :func:`load_model` -- the file checks of :mod:`.modelfile` (readable, numbers
  finite as written, includes and assets confined to the model's folder), then
  ``MjModel.from_xml_path`` and the checks above.
"""
from __future__ import annotations

import os

import mujoco
import numpy as np

from .errors import ModelError, SimulationError
from .modelfile import check_confined, check_model_file, check_xml_numbers, one_line

# ------------------------------------------------------------------------- the compiled model
# Fields where an infinite value is a legitimate *one-sided* bound: column 0
# may be -inf (no lower bound), column 1 may be +inf (no upper bound). MuJoCo
# uses these only in comparisons and clamps; measured with MuJoCo 4.1, a
# model with each of them one-sided steps 2000 times with a finite state and
# no warning. Every other field, and NaN anywhere, is refused.
INF_BOUNDS = {
    "jnt_range": "one-sided joint limit",
    "tendon_range": "one-sided tendon length limit",
    "actuator_ctrlrange": "one-sided control clamp",
    "actuator_forcerange": "one-sided actuator force clamp",
    "actuator_actrange": "one-sided activation clamp",
    "jnt_actfrcrange": "one-sided clamp of the actuator force at a joint",
    "tendon_actfrcrange": "one-sided clamp of the actuator force at a tendon",
}
_KIND = {"body": ("body", "nbody"), "jnt": ("joint", "njnt"), "geom": ("geom", "ngeom"),
         "site": ("site", "nsite"), "cam": ("camera", "ncam"), "light": ("light", "nlight"),
         "flex": ("flex", "nflex"), "mesh": ("mesh", "nmesh"), "skin": ("skin", "nskin"),
         "hfield": ("hfield", "nhfield"), "tex": ("texture", "ntex"),
         "mat": ("material", "nmat"), "pair": ("pair", "npair"),
         "exclude": ("exclude", "nexclude"), "eq": ("equality", "neq"),
         "tendon": ("tendon", "ntendon"), "actuator": ("actuator", "nu"),
         "sensor": ("sensor", "nsensor"), "numeric": ("numeric", "nnumeric"),
         "tuple": ("tuple", "ntuple"), "key": ("key", "nkey")}
# arrays whose rows are vertices, samples or nodes, not elements of their prefix
_POOLS = {"mesh_vert", "mesh_normal", "mesh_polynormal", "mesh_texcoord", "hfield_data",
          "flex_vert", "flex_vert0", "flex_node", "flex_node0", "flex_texcoord",
          "flex_stiffness", "flex_bending", "skin_vert", "skin_texcoord", "skin_bonebindpos",
          "skin_bonebindquat", "skin_bonevertweight", "numeric_data", "tuple_objprm"}


def _name(model, kind: str, i: int) -> str:
    obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
    name = mujoco.mj_id2name(model, obj, int(i))
    return f"{kind} '{name}'" if name else f"{kind} #{i}"


def _joint_of_qpos(model, i: int) -> int:
    return int(np.searchsorted(model.jnt_qposadr, i, side="right") - 1)


def _owner(model, field: str, row: int) -> str:
    """' of joint 'x'' and the like, or '' when the row is not an element."""
    if field in ("qpos0", "qpos_spring") and model.njnt:
        return f" of {_name(model, 'joint', _joint_of_qpos(model, row))}"
    if field.startswith("dof_"):
        return f" of {_name(model, 'joint', model.dof_jntid[row])}"
    prefix = field.split("_")[0]
    if field in _POOLS or prefix not in _KIND:
        return ""
    kind, count = _KIND[prefix]
    if getattr(model, count) != len(getattr(model, field)):
        return ""
    return f" of {_name(model, kind, row)}"


def _index(idx) -> str:
    return "".join(f"[{int(i)}]" for i in idx)


def _bad_mask(field: str, a: np.ndarray) -> np.ndarray:
    bad = ~np.isfinite(a)
    if field in INF_BOUNDS and a.ndim == 2 and a.shape[1] == 2:
        bad[:, 0] &= ~(a[:, 0] == -np.inf)
        bad[:, 1] &= ~(a[:, 1] == np.inf)
    return bad


def _struct_values(obj, prefix: str):
    """(name, array) of the float fields of an option/statistic/visual struct, recursively."""
    for name in dir(obj):
        if name.startswith("_"):
            continue
        value = getattr(obj, name)
        if isinstance(value, float):
            yield f"{prefix}.{name}", np.array(value)
        elif isinstance(value, np.ndarray) and value.dtype.kind == "f":
            yield f"{prefix}.{name}", value
        elif type(value).__module__.startswith("mujoco") and not callable(value):
            yield from _struct_values(value, f"{prefix}.{name}")


# quantities the compiler derives from the others: listed after the inputs they came from
_DERIVED = {"actuator_acc0", "actuator_length0", "actuator_lengthrange", "body_subtreemass",
            "geom_rbound", "geom_aabb", "bvh_aabb", "dof_M0", "tendon_length0"}


def _derived(field: str) -> bool:
    return field in _DERIVED or "invweight0" in field or field.endswith(("pos0", "mat0", "dir0"))


def nonfinite_fields(model: mujoco.MjModel) -> list[str]:
    """Every non-finite number of the compiled model, as ``field[i][j] of kind 'name' is nan``.

    Inputs come first, then what the compiler derived from them, then the
    ``opt``, ``stat`` and ``vis`` structs.
    """
    found = []
    for field in sorted(dir(model), key=lambda f: (_derived(f), f)):
        a = getattr(model, field) if not field.startswith("_") else None
        if not (isinstance(a, np.ndarray) and a.dtype.kind == "f" and a.size):
            continue
        for idx in np.argwhere(_bad_mask(field, a)):
            found.append(f"{field}{_index(idx)}{_owner(model, field, idx[0])} is {a[tuple(idx)]}")
    for sub in ("opt", "stat", "vis"):
        for name, a in _struct_values(getattr(model, sub), sub):
            for idx in np.argwhere(~np.isfinite(a)):
                found.append(f"{name}{_index(idx)} is {a[tuple(idx)]}")
    return found


def check_finite_model(model: mujoco.MjModel, path: str | os.PathLike | None) -> None:
    """Raise ModelError naming each NaN/inf of the compiled model (the first three).

    Inf is accepted only as the open side of the bounds in :data:`INF_BOUNDS`.
    The option (``opt``: timestep, gravity, impratio, ...), statistic and
    visual structs are checked too.
    """
    found = nonfinite_fields(model)
    if found:
        more = f" (and {len(found) - 3} more)" if len(found) > 3 else ""
        raise ModelError(path, "non-finite value in the compiled model: "
                               + "; ".join(found[:3]) + more)


# ------------------------------------------------------------------- physically plausible sizes
#: the magnitudes (SI units) a length, mass or inertia may have: MuJoCo treats values below
#: mjMINVAL = 1e-15 as zero, and in double precision a model spanning more than about 24
#: decades (1e-12 beside 1e12) cannot be stepped with any accuracy
PLAUSIBLE = (1e-12, 1e12)
#: fields checked, with their unit and kind; sizes, masses and inertias may be zero (a plane's
#: infinite size, a frame body) but not tiny; positions only must not be huge
_SIZES = {"body_mass": ("kg", "body", "mass"), "body_inertia": ("kg m^2", "body", "inertia"),
          "geom_size": ("m", "geom", "size")}
_POSITIONS = {"body_pos": ("m", "body", "pos"), "body_ipos": ("m", "body", "ipos"),
              "geom_pos": ("m", "geom", "pos"), "jnt_pos": ("m", "joint", "pos"),
              "site_pos": ("m", "site", "pos")}


def implausible_fields(model: mujoco.MjModel) -> list[str]:
    """Every length, mass or inertia outside :data:`PLAUSIBLE`, as ``geom 'g' size[0] = 1e-300 m``."""
    lo, hi = PLAUSIBLE
    found = []
    for fields, tiny in ((_SIZES, True), (_POSITIONS, False)):
        for field, (unit, kind, attr) in fields.items():
            a = np.abs(np.asarray(getattr(model, field), float))
            if not a.size:
                continue
            bad = (a > hi) | ((a < lo) & (a > 0) if tiny else False)
            for row, col in np.argwhere(bad.reshape(len(a), -1)):
                value = getattr(model, field)[row].ravel()[col]
                found.append(f"{_name(model, kind, row)} {attr}[{col}] = {value:g} {unit}")
    return found


def check_plausible(model: mujoco.MjModel, path: str | os.PathLike | None) -> None:
    """ModelError naming each length, mass or inertia outside :data:`PLAUSIBLE` (the first three).

    Such a model compiles, but what it computes cannot be told from rounding, and the
    tolerances a system derives from it (a position figure divided by a radius) would
    become larger than anything a run can produce.
    """
    found = implausible_fields(model)
    if found:
        more = f" (and {len(found) - 3} more)" if len(found) > 3 else ""
        raise ModelError(path, "outside what a simulation resolves in double precision (sizes, "
                               f"masses and inertias from {PLAUSIBLE[0]:g} to {PLAUSIBLE[1]:g} in "
                               "SI units): " + "; ".join(found[:3]) + more)


# ------------------------------------------------------------------------------ the simulation
_STATE = ("qpos", "qvel", "qacc", "act", "ctrl", "efc_force")


def _state_owner(model, data, field: str, i: int) -> str:
    if field == "qpos" and model.njnt:
        return f" ({_name(model, 'joint', _joint_of_qpos(model, i))})"
    if field in ("qvel", "qacc"):
        return f" ({_name(model, 'joint', model.dof_jntid[i])})"
    if field == "ctrl":
        return f" ({_name(model, 'actuator', i)})"
    if field == "act":
        adr = model.actuator_actadr
        return f" ({_name(model, 'actuator', int(np.flatnonzero((adr >= 0) & (adr <= i))[-1]))})"
    if field == "efc_force":
        t, j = int(data.efc_type[i]), int(data.efc_id[i])
        kind = {int(mujoco.mjtConstraint.mjCNSTR_EQUALITY): "equality",
                int(mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT): "joint",
                int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF): "dof",
                int(mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON): "tendon",
                int(mujoco.mjtConstraint.mjCNSTR_FRICTION_TENDON): "tendon"}.get(t)
        if kind == "dof":
            return f" (friction of {_name(model, 'joint', model.dof_jntid[j])})"
        return f" ({_name(model, kind, j)})" if kind else f" (contact #{j})"
    return ""


def check_finite_data(model: mujoco.MjModel, data: mujoco.MjData,
                      path: str | os.PathLike | None) -> None:
    """Raise SimulationError on NaN/inf in qpos, qvel, qacc, act, ctrl or efc_force.

    The message names the array, the index, the joint/actuator/constraint it
    belongs to and the simulation time in seconds. (A NaN in a constraint's
    parameters shows only in efc_force: MuJoCo then leaves qacc at zero and
    issues no warning.)
    """
    found = []
    for field in _STATE:
        a = np.asarray(getattr(data, field))
        for i in np.flatnonzero(~np.isfinite(a))[:3]:
            found.append(f"{field}[{i}]{_state_owner(model, data, field, int(i))} = {a[i]}")
    if found:
        raise SimulationError(path, f"non-finite state at t={data.time:.6g} s: "
                                    + "; ".join(found[:3]))


# ------------------------------------------------------------------------------------ loading
def load_model(path: str | os.PathLike, allow_outside: bool = False) -> mujoco.MjModel:
    """Compile an MJCF file inside every check of this module.

    :func:`check_model_file`, :func:`check_confined` (unless ``allow_outside``),
    ``MjModel.from_xml_path`` with its error folded by :func:`one_line`, then
    :func:`check_finite_model`. A MuJoCo warning printed while compiling (for
    example "XML contains a 'NaN'") is caught instead of printed and, if the
    model is otherwise fine, raised as a ModelError too.
    """
    p = check_model_file(path)
    check_confined(p, allow_outside=allow_outside)
    check_xml_numbers(p)
    warnings: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(warnings.append)
    try:
        model = mujoco.MjModel.from_xml_path(os.fspath(p))
    except ValueError as exc:     # MuJoCo reports parse and compile errors as ValueError
        raise ModelError(p, f"MuJoCo could not load the MJCF: {one_line(str(exc))}") from None
    finally:
        mujoco.set_mju_user_warning(previous)
    check_finite_model(model, p)
    check_plausible(model, p)
    if warnings:
        raise ModelError(p, f"MuJoCo warned while compiling: {one_line('; '.join(warnings))}")
    return model
