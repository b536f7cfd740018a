"""The parameter axes of a sweep's plots: each swept parameter's unit and ticks at its sampled values."""
from __future__ import annotations

from pathlib import Path

#: the most tick labels on a parameter axis (more sampled values: every k-th one is labelled)
MAX_TICKS = 9
#: MjSpec fields and their units (a joint's depend on its type: hinge and ball turn, slide moves)
FIELD_UNITS = {"mass": "kg", "inertia": "kg m²", "diaginertia": "kg m²", "fullinertia": "kg m²",
               "pos": "m", "ipos": "m", "size": "m", "fromto": "m", "radius": "m", "length": "m",
               "margin": "m", "gap": "m", "timestep": "s", "density": "kg/m³", "gravity": "m/s²",
               "gear": "1", "impratio": "1"}
JOINT_UNITS = {"damping": ("N m s/rad", "N s/m"), "stiffness": ("N m/rad", "N/m"),
               "armature": ("kg m²", "kg"), "frictionloss": ("N m", "N")}

def parameter_unit(axis, base: Path | None = None) -> str:
    """The unit of a swept parameter (``""`` when not known): by its field, a joint's by its type
    (read from the ``base`` MJCF), a geom's ``friction`` per index (1, then m for the torsional and
    rolling coefficients)."""
    name = axis.name.split("[")[0]
    field = getattr(axis, "field", name.rsplit(".", 1)[-1])
    index = getattr(axis, "index", int(axis.name.split("[")[1].rstrip("]")) if "[" in axis.name else None)
    element = getattr(axis, "element", name.rsplit(".", 1)[0])
    if field == "friction":
        return "1" if not index else "m"
    if field in JOINT_UNITS:
        turns = True
        if base is not None:
            import mujoco
            joint = mujoco.MjSpec.from_file(str(base)).joint(element)
            turns = joint is None or joint.type != mujoco.mjtJoint.mjJNT_SLIDE
        return JOINT_UNITS[field][0 if turns else 1]
    return FIELD_UNITS.get(field, "")


def axis_label(axis, unit: str) -> str:
    """``pendulum.mass [kg]`` (``[1]`` for a ratio, the name alone when the unit is not known)."""
    return f"{axis.name} [{unit}]" if unit else axis.name


def parameter_ticks(ax_axis, values) -> None:
    """Ticks at the sampled values (every k-th of more than :data:`MAX_TICKS`, the ends kept)."""
    from matplotlib.ticker import FixedLocator, FormatStrFormatter, NullLocator
    v = list(values)
    k = max(1, -(-len(v) // MAX_TICKS))
    shown = v[::k] if (len(v) - 1) % k == 0 else v[::k] + [v[-1]]
    ax_axis.set_major_locator(FixedLocator(shown))
    ax_axis.set_major_formatter(FormatStrFormatter("%.4g"))
    ax_axis.set_minor_locator(NullLocator())
