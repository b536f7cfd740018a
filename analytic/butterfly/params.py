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
:class:`~crossval.errors.ModelError` is raised.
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
        caps = [k for k in range(model.ngeom) if model.geom_bodyid[k] == frame
                and model.geom_type[k] == mujoco.mjtGeom.mjGEOM_CAPSULE
                and model.geom_contype[k] | model.geom_conaffinity[k]]
        if len(caps) < 8:
            raise ModelError(path, "body 'frame' has no capsule chain for the plate edges")
        re = model.geom_size[caps, 0]
        if np.ptp(re) > 1e-15:
            raise ModelError(path, "edge capsules must all have the same radius")
        re = positive(path, "edge capsule radius", re[0])
        rho = np.sqrt(R * R - d * d)
        ends = []
        for k in caps:
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, model.geom_quat[k])
            half = model.geom_size[k, 1] * rot.reshape(3, 3)[:, 2]
            ends += [model.geom_pos[k] - half, model.geom_pos[k] + half]
        ends = np.array(ends)
        outline = Outline(a, b, rho)
        _, dist = outline.footpoint(ends[:, [0, 2]])
        err_plane = np.abs(dist + re * rho / R)
        err_y = np.abs(np.abs(ends[:, 1]) - d * (1.0 + re / R))
        err = float(max(err_plane.max(), err_y.max()))
        if err > EDGE_CHECK_TOL:
            raise ModelError(path, f"plate edge capsules deviate {err:.3g} m from the stated outline "
                                   f"butterfly_outline/contact_half_distance (tolerance {EDGE_CHECK_TOL} m)")
        mu = max(float(model.geom_friction[spheres[0], 0]), float(model.geom_friction[caps, 0].max()))
        positive(path, "friction", mu)
        return cls(float(a), float(b), float(d), R, m, Jb, frame_inertia, damping, g, mu, re,
                   len(caps) // 2, err, str(path) if path is not None else "")
