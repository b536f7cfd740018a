"""Reading and validating a butterfly MJCF into :class:`analytic.butterfly.params.Params`.

The MJCF is the single source of the physical numbers (table in
:mod:`analytic.butterfly.params`).  Besides reading, :func:`load` refuses loudly:

* :class:`~crossval.core.errors.ModelError`: missing names or numerics, non-physical values,
  capsule ends off the stated outline, a chain that is not closed and contiguous, plates that
  are not two mirror images at y = +-w with equal piece counts, a ball sphere whose
  contype/conaffinity cannot meet the edges, a chord ripple beyond the 1e-4 m measuring bracket;
* :class:`~crossval.core.errors.OutsideAnalyticModel`: a valid file the analytic model cannot
  represent: a rotated or displaced frame, a hinge not about +y, hinge stiffness, gravity not
  along -z, and a **contact time constant below 2 x timestep** (:func:`check_contact_time_constant`).
"""
from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from analytic.butterfly.geometry import Outline
from analytic.butterfly.params import Params
from crossval.core.errors import ModelError, OutsideAnalyticModel
from crossval.core.mjcf import (inertia_about_axis, load_model, nonnegative, positive, require,
                                require_contact_timeconst)
from crossval.core.signals import steps_per_period

#: Tolerance on the capsule ends against the stated outline, m. The generator
#: writes 12 significant digits (1e-13 m); 1e-9 m catches any edit of the
#: outline numbers or of the plates without flagging float round-off.
EDGE_CHECK_TOL = 1e-9
#: Smallest contact time constant (solref[0]) in units of the timestep: MuJoCo's own safety
#: limit. Below it MuJoCo silently raises the time constant to 2 dt (unless refsafe is
#: disabled, when the contact is unstable), so the file would not describe the contact that runs;
#: the accuracy analysis (notes/butterfly.md) was made at exactly 2 dt.
MIN_TIMECONST_STEPS = 2.0
REQUIRED = {"body": ("frame", "ball"), "actuator": ("frame_motor",)}


def load(path: str | Path) -> Params:
    """Compile, read and validate one MJCF file (the ripple measured coarsely, 2000 samples;
    the hold period must be a whole number of timesteps)."""
    from .mjcf_geometry import centre_locus_ripple
    from .scenarios import PERIOD
    model = load_model(path)
    params = read_params(model, path)
    steps_per_period(PERIOD, model.opt.timestep, path)
    centre_locus_ripple(model, params, n_samples=2000)
    return params


def _numeric(model, path, name, size):
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        raise ModelError(path, f"missing <custom><numeric name=\"{name}\"> ({size} values)")
    adr, n = model.numeric_adr[i], model.numeric_size[i]
    if n != size:
        raise ModelError(path, f"numeric '{name}' must have {size} values, has {n}")
    return np.array(model.numeric_data[adr:adr + n], float)


def read_params(model: mujoco.MjModel, path: str | Path | None = None) -> Params:
    """Every parameter from the compiled model, with the checks listed in the module docstring."""
    ids = require(model, path, body=REQUIRED["body"], actuator=REQUIRED["actuator"])
    frame, ball = ids["frame"], ids["ball"]
    a, b = _numeric(model, path, "butterfly_outline", 2)
    (d,) = _numeric(model, path, "butterfly_contact_half_distance", 1)
    positive(path, "butterfly_outline a", a)
    nonnegative(path, "butterfly_outline b", b)
    if b >= a:
        raise ModelError(path, f"butterfly_outline: need b < a (delta > 0), got a={a}, b={b}")
    positive(path, "butterfly_contact_half_distance", d)
    frame_inertia, damping = _read_frame(model, path, frame, ball)
    sphere, R, m, Jb, g = _read_ball(model, path, ball, d)
    caps, re, err = _read_edges(model, path, frame, a, b, d, R)
    _check_collides(path, model, sphere, caps)
    check_contact_time_constant(model, path, [sphere, *caps])
    mu = max(float(model.geom_friction[sphere, 0]), float(model.geom_friction[caps, 0].max()))
    positive(path, "friction", mu)
    return Params(float(a), float(b), float(d), R, m, Jb, frame_inertia, damping, g, mu, re,
                  len(caps) // 2, err, str(path) if path is not None else "")


def _read_frame(model, path, frame, ball):
    """Frame inertia about the hinge (with armature) and hinge damping; the frame's placement."""
    jnts = [j for j in range(model.njnt) if model.jnt_bodyid[j] == frame]
    if len(jnts) != 1 or model.jnt_type[jnts[0]] != mujoco.mjtJoint.mjJNT_HINGE:
        raise OutsideAnalyticModel(path, "body 'frame' must have exactly one hinge joint")
    j = jnts[0]
    axis = model.jnt_axis[j]
    if not np.allclose(np.abs(axis), [0, 1, 0], atol=1e-12) or axis[1] < 0:
        raise OutsideAnalyticModel(path, f"frame hinge axis must be +y, got {axis}")
    if np.linalg.norm(model.body_pos[frame]) > 1e-12 or np.linalg.norm(model.body_ipos[frame]) > 1e-12:
        raise OutsideAnalyticModel(path, "frame centre of mass and hinge must be at the world origin")
    if not np.allclose(model.body_quat[frame], [1.0, 0.0, 0.0, 0.0], rtol=0, atol=1e-12):
        # the hinge axis, the plate geoms and the outline are read in the frame body's own
        # coordinates; a rotated frame body would turn all of them in the world
        raise OutsideAnalyticModel(path, f"body 'frame' must not be rotated (body quat "
                                         f"{model.body_quat[frame]}, need 1 0 0 0)")
    if model.body_parentid[frame] != 0 or model.body_parentid[ball] != 0:
        raise OutsideAnalyticModel(path, "bodies 'frame' and 'ball' must be children of the world")
    positive(path, "body 'frame' mass", model.body_mass[frame])
    dof = model.jnt_dofadr[j]
    inertia = positive(path, "frame inertia about the hinge",
                       inertia_about_axis(model, frame, np.array([0.0, 1.0, 0.0]))
                       + nonnegative(path, "frame_hinge armature", model.dof_armature[dof]))
    damping = nonnegative(path, "frame_hinge damping", model.dof_damping[dof])
    if model.jnt_stiffness[j] != 0:
        raise OutsideAnalyticModel(path, "frame_hinge stiffness is not in the analytic model")
    return inertia, damping


def _read_ball(model, path, ball, d):
    """The ball's sphere geom id, radius R, mass, inertia about +y, and gravity."""
    bj = [j for j in range(model.njnt) if model.jnt_bodyid[j] == ball]
    if len(bj) != 1 or model.jnt_type[bj[0]] != mujoco.mjtJoint.mjJNT_FREE:
        raise OutsideAnalyticModel(path, "body 'ball' must have exactly one free joint")
    spheres = [g for g in range(model.ngeom) if model.geom_bodyid[g] == ball
               and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    if len(spheres) != 1:
        raise ModelError(path, "body 'ball' must have exactly one sphere geom")
    R = positive(path, "ball geom radius", model.geom_size[spheres[0], 0])
    if R <= d:
        raise ModelError(path, f"ball radius {R} must exceed the contact half-distance {d}")
    m = positive(path, "body 'ball' mass", model.body_mass[ball])
    Jb = positive(path, "body 'ball' inertia", inertia_about_axis(model, ball, np.array([0.0, 1.0, 0.0])))
    if np.linalg.norm(model.body_ipos[ball]) > 1e-12:
        raise OutsideAnalyticModel(path, "ball centre of mass must be at the sphere centre")
    gvec = model.opt.gravity
    if abs(gvec[0]) > 0 or abs(gvec[1]) > 0:
        raise OutsideAnalyticModel(path, f"gravity must be along -z, got {gvec}")
    g = positive(path, "gravity (-opt.gravity[2])", -gvec[2])
    return spheres[0], R, m, Jb, g


def _read_edges(model, path, frame, a, b, d, R):
    """The plate capsules, checked against the stated outline; (ids, edge radius, max deviation)."""
    caps, A, Bn = edge_capsules(model, frame)
    if len(caps) < 8:
        raise ModelError(path, "body 'frame' has no capsule chain for the plate edges")
    re = model.geom_size[caps, 0]
    if np.ptp(re) > 1e-15:
        raise ModelError(path, "edge capsules must all have the same radius")
    re = positive(path, "edge capsule radius", re[0])
    rho = np.sqrt(R * R - d * d)
    ends = np.vstack([A, Bn])
    _, dist = Outline(a, b, rho).footpoint(ends[:, [0, 2]])
    err_plane = np.abs(dist + re * rho / R)
    err_y = np.abs(np.abs(ends[:, 1]) - d * (1.0 + re / R))
    err = float(max(err_plane.max(), err_y.max()))
    if err > EDGE_CHECK_TOL:
        raise ModelError(path, f"plate edge capsules deviate {err:.3g} m from the stated outline "
                               f"butterfly_outline/contact_half_distance (tolerance {EDGE_CHECK_TOL} m)")
    _check_plates(path, A, Bn)
    return caps, re, err


def check_contact_time_constant(model: mujoco.MjModel, path, geoms) -> None:
    """Refuse a contact time constant below 2 x timestep as outside the model (OutsideAnalyticModel).

    Through the core's one diagnosis (:func:`crossval.core.mjcf.require_contact_timeconst`: every
    ball/edge geom, or the explicit ``<pair>`` elements that replace them; a direct solref is
    converted to its time constant), with MuJoCo's own safety limit as the bound
    (:data:`MIN_TIMECONST_STEPS`); the ``override`` option, which replaces every contact's solref,
    is refused as well.
    """
    limit = MIN_TIMECONST_STEPS * float(model.opt.timestep)
    if model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_OVERRIDE:
        raise OutsideAnalyticModel(path, "option flag override (o_solref/o_solimp/o_margin) replaces the contact "
                                         "parameters the MJCF declares; not supported")
    require_contact_timeconst(model, path, list(geoms), limit,
                              f"2 x timestep, MuJoCo's safety limit: below it MuJoCo silently runs {limit:g} s, "
                              "so the file would not describe the contact that is simulated")


def edge_capsules(model: mujoco.MjModel, frame: int):
    """The colliding capsules of body ``frame`` and their axis end points (world = frame coords).

    Returns (ids, A, B): ``A[k]``, ``B[k]`` (3,) are the two ends of capsule ``ids[k]``.
    Capsules with contype = conaffinity = 0 are decoration and not part of the chain.
    """
    caps = np.flatnonzero((model.geom_bodyid == frame)
                          & (model.geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE)
                          & ((model.geom_contype | model.geom_conaffinity) != 0))
    rot = np.empty((len(caps), 9))
    for i, k in enumerate(caps):
        mujoco.mju_quat2Mat(rot[i], model.geom_quat[k])
    half = model.geom_size[caps, 1:2] * rot[:, [2, 5, 8]]
    pos = model.geom_pos[caps]
    return [int(k) for k in caps], pos - half, pos + half


def chain_order(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Indices of the capsules sorted by the outline angle atan2(x, z) of their midpoints."""
    mid = 0.5 * (A + B)
    return np.argsort(np.arctan2(mid[:, 0], mid[:, 2]))


def _check_plates(path, A, B):
    """Two plates at y = +-w with the same number of pieces, mirror images of each other, each
    a closed contiguous chain (consecutive capsules share an end point, the last meets the first)."""
    y = 0.5 * (A[:, 1] + B[:, 1])
    plates = {}
    for name, sel in (("front (y > 0)", y > 0), ("back (y < 0)", y < 0)):
        if not sel.any():
            raise ModelError(path, f"the {name} plate has no edge capsules: need two parallel plates")
        a, b = A[sel], B[sel]
        o = chain_order(a, b)
        a, b = a[o], b[o]
        nxt = np.roll(np.arange(len(a)), -1)
        gap = np.minimum.reduce([np.linalg.norm(e - f[nxt], axis=1)
                                 for e in (a, b) for f in (a, b)])
        if gap.max() > EDGE_CHECK_TOL:
            k = int(np.argmax(gap))
            raise ModelError(path, f"the {name} plate's capsule chain is not closed and contiguous: "
                                   f"pieces {k} and {nxt[k]} (by outline angle) are {gap.max():.3g} m apart")
        plates[name] = (a, b)
    (af, bf), (ab, bb) = plates.values()
    if len(af) != len(ab):
        raise ModelError(path, f"the two plates have {len(af)} and {len(ab)} edge capsules: they must be "
                               "mirror images (same pieces at y = +w and y = -w)")
    mirror = np.array([1.0, -1.0, 1.0])
    dev = min(np.abs(af - ab * mirror).max() + np.abs(bf - bb * mirror).max(),
              np.abs(af - bb * mirror).max() + np.abs(bf - ab * mirror).max())
    if dev > EDGE_CHECK_TOL:
        raise ModelError(path, f"the two plates are not mirror images about y = 0 (deviation {dev:.3g} m)")


def _check_collides(path, model, sphere, caps):
    """The ball's sphere must be able to collide with every edge capsule (MuJoCo's bitmask rule)."""
    ct, ca = int(model.geom_contype[sphere]), int(model.geom_conaffinity[sphere])
    bad = [k for k in caps if not (ct & int(model.geom_conaffinity[k]) or int(model.geom_contype[k]) & ca)]
    if bad:
        raise ModelError(path, f"the ball's sphere (contype {ct}, conaffinity {ca}) cannot collide with "
                               f"{len(bad)} of the {len(caps)} edge capsules (contype/conaffinity masks)")
