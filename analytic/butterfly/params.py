"""Physical parameters of the butterfly robot, read from the compiled MJCF (the single source).

Everything the analytic models need comes from the MjModel:

=====================  ===========================================================
field                  MJCF source
=====================  ===========================================================
outline_a, outline_b   ``<numeric name="butterfly_outline">`` (delta = a - b cos 2 beta)
half_distance          ``<numeric name="butterfly_contact_half_distance">`` (d)
ball_radius            size of the sphere geom of body ``ball`` (R)
ball_mass              body ``ball`` mass
ball_inertia           body ``ball`` inertia about the motor-axis direction (+y)
frame_inertia          body ``frame`` inertia about its hinge axis + hinge armature
frame_damping          hinge damping, N m s/rad
gravity                -opt.gravity[2]
friction               max friction of ball geom and edge geoms (MuJoCo's mixing rule)
edge_radius, n_pieces  the capsule chain (only to check it and to size the ripple)
=====================  ===========================================================

The capsule chain is checked against the outline: every capsule end must lie on
the outline offset by -r_e rho / R in the plane, at y = +-d (1 + r_e/R) (see
``build_mjcf.py``); otherwise the XML's plates and its stated outline disagree and
:class:`~crossval.errors.ModelError` is raised. Also raised: a chain that is not closed and
contiguous (consecutive capsules share an end point), plates that are not two mirror images at
y = +-w with equal piece counts, a ball sphere whose contype/conaffinity cannot meet the edges;
a rotated frame body is :class:`~crossval.errors.OutsideAnalyticModel`.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import mujoco
import numpy as np

from crossval.errors import ModelError, OutsideAnalyticModel
from crossval.mjcf import inertia_about_axis, nonnegative, positive, require

from .geometry import Outline

#: Tolerance on the capsule ends against the stated outline, m. The generator
#: writes 12 significant digits (1e-13 m); 1e-9 m catches any edit of the
#: outline numbers or of the plates without flagging float round-off.
EDGE_CHECK_TOL = 1e-9


def _numeric(model, path, name, size):
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        raise ModelError(path, f"missing <custom><numeric name=\"{name}\"> ({size} values)")
    adr, n = model.numeric_adr[i], model.numeric_size[i]
    if n != size:
        raise ModelError(path, f"numeric '{name}' must have {size} values, has {n}")
    return np.array(model.numeric_data[adr:adr + n], float)


@dataclass(frozen=True)
class Params:
    """Butterfly-robot parameters (SI units), read by :meth:`from_model`."""

    outline_a: float
    outline_b: float
    half_distance: float
    ball_radius: float
    ball_mass: float
    ball_inertia: float
    frame_inertia: float
    frame_damping: float
    gravity: float
    friction: float
    edge_radius: float
    n_pieces: int
    edge_error: float
    source: str = ""

    @property
    def rho(self) -> float:
        """Effective rolling radius sqrt(R^2 - d^2), m."""
        return float(np.sqrt(self.ball_radius**2 - self.half_distance**2))

    @property
    def vertex_arc_radius(self) -> float:
        """In-plane radius rho' = rho (1 + r_e / R) of the ball-centre arcs at the capsule-chain vertices, m.

        On a convex stretch the ball crosses each vertex on a sphere of radius R + r_e about
        the shared capsule end (at y = +-d (1 + r_e/R)): in the mid-plane an arc of radius
        sqrt((R + r_e)^2 - d^2 (1 + r_e/R)^2) = rho (1 + r_e/R). The ball can follow it only
        while the in-plane normal force exceeds the arc's centripetal demand m v^2 / rho'
        (v the speed along the centre path); faster, it hops from chord to chord.
        """
        return self.rho * (1.0 + self.edge_radius / self.ball_radius)

    @property
    def traction_limit(self) -> float:
        """Largest in-plane traction per unit in-plane normal force, mu R / rho (dimensionless).

        Each plate touches the ball at a point out of the mid-plane: the contact normal is
        tilted by atan(d / rho) = 49 deg from the plane. With f_n the normal force of one
        contact, the two contacts give the in-plane normal force N = 2 f_n rho / R, while the
        friction along the outline tangent t (which lies in both contact planes) can reach
        2 mu f_n = mu (R / rho) N. So rolling holds while |T| < mu R / rho N (1.53 mu here)::

                  ball centre o
                             /|      N_inplane = f_n cos(49 deg) = f_n rho / R per contact
                          R / | d
                           /  |
              plate corner *---   (friction along t: up to mu f_n per contact)
        """
        return self.friction * self.ball_radius / self.rho

    @cached_property
    def outline(self) -> Outline:
        """The exact outline and ball-centre path for these parameters (built once)."""
        return Outline(self.outline_a, self.outline_b, self.rho)

    def vector(self) -> tuple:
        """(a, b, rho, m, J_b, J_f, g, c) in the order the generated code expects."""
        return (self.outline_a, self.outline_b, self.rho, self.ball_mass, self.ball_inertia,
                self.frame_inertia, self.gravity, self.frame_damping)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, path: str | Path | None = None) -> "Params":
        ids = require(model, path, body=("frame", "ball"), actuator=("frame_motor",))
        frame, ball = ids["frame"], ids["ball"]
        a, b = _numeric(model, path, "butterfly_outline", 2)
        (d,) = _numeric(model, path, "butterfly_contact_half_distance", 1)
        positive(path, "butterfly_outline a", a)
        nonnegative(path, "butterfly_outline b", b)
        if b >= a:
            raise ModelError(path, f"butterfly_outline: need b < a (delta > 0), got a={a}, b={b}")
        positive(path, "butterfly_contact_half_distance", d)

        # --- frame: one hinge about +y through its centre of mass at the world origin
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
        frame_inertia = positive(path, "frame inertia about the hinge",
                                 inertia_about_axis(model, frame, np.array([0.0, 1.0, 0.0]))
                                 + nonnegative(path, "frame_hinge armature", model.dof_armature[dof]))
        damping = nonnegative(path, "frame_hinge damping", model.dof_damping[dof])
        if model.jnt_stiffness[j] != 0:
            raise OutsideAnalyticModel(path, "frame_hinge stiffness is not in the analytic model")

        # --- ball: free joint, a sphere geom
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

        # --- plate edges: capsules of the frame, checked against the outline
        caps, A, Bn = edge_capsules(model, frame)
        if len(caps) < 8:
            raise ModelError(path, "body 'frame' has no capsule chain for the plate edges")
        re = model.geom_size[caps, 0]
        if np.ptp(re) > 1e-15:
            raise ModelError(path, "edge capsules must all have the same radius")
        re = positive(path, "edge capsule radius", re[0])
        rho = np.sqrt(R * R - d * d)
        ends = np.vstack([A, Bn])
        outline = Outline(a, b, rho)
        _, dist = outline.footpoint(ends[:, [0, 2]])
        err_plane = np.abs(dist + re * rho / R)
        err_y = np.abs(np.abs(ends[:, 1]) - d * (1.0 + re / R))
        err = float(max(err_plane.max(), err_y.max()))
        if err > EDGE_CHECK_TOL:
            raise ModelError(path, f"plate edge capsules deviate {err:.3g} m from the stated outline "
                                   f"butterfly_outline/contact_half_distance (tolerance {EDGE_CHECK_TOL} m)")
        _check_plates(path, A, Bn)
        _check_collides(path, model, spheres[0], caps)
        mu = max(float(model.geom_friction[spheres[0], 0]), float(model.geom_friction[caps, 0].max()))
        positive(path, "friction", mu)
        return cls(float(a), float(b), float(d), R, m, Jb, frame_inertia, damping, g, mu, re,
                   len(caps) // 2, err, str(path) if path is not None else "")


def edge_capsules(model: mujoco.MjModel, frame: int):
    """The colliding capsules of body ``frame`` and their axis end points (world = frame coords).

    Returns (ids, A, B): ``A[k]``, ``B[k]`` (3,) are the two ends of capsule ``ids[k]``.
    Capsules with contype = conaffinity = 0 are decoration and not part of the chain.
    """
    caps = [k for k in range(model.ngeom) if model.geom_bodyid[k] == frame
            and model.geom_type[k] == mujoco.mjtGeom.mjGEOM_CAPSULE
            and model.geom_contype[k] | model.geom_conaffinity[k]]
    A, B = np.empty((len(caps), 3)), np.empty((len(caps), 3))
    rot = np.empty(9)
    for i, k in enumerate(caps):
        mujoco.mju_quat2Mat(rot, model.geom_quat[k])
        half = model.geom_size[k, 1] * rot.reshape(3, 3)[:, 2]
        A[i], B[i] = model.geom_pos[k] - half, model.geom_pos[k] + half
    return caps, A, B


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
