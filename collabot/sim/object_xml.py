"""MJCF of an ObjectModel as a robosuite object: one free body of box and cylinder geoms.

The body carries an explicit ``<inertial>`` from the ObjectModel, so MuJoCo takes mass and
inertia from there instead of summing geom densities: overlapping parts (a rung entering a leg)
would otherwise count their shared volume twice. The geoms keep the density anyway, so a model
compiled with ``inertiafromgeom="true"`` still weighs the same for objects whose parts only touch.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from robosuite.models.objects import MujocoXMLObject

from collabot.geometry import quat_wxyz_from_matrix
from collabot.objects import BoxPart, CylinderPart, ObjectModel
from collabot.objects.parts import Part


def object_mjcf(obj: ObjectModel) -> str:
    """The object's MJCF text: geoms for contact, the body's mass and inertia from ``obj``."""
    geoms = "\n".join(_geom(part, obj) for part in obj.parts)
    lower, upper = obj.bounds
    top = upper[2]
    radius = max(abs(lower[0]), abs(upper[0]))
    return f"""<mujoco model="{obj.id}">
  <worldbody>
    <body>
      <body name="object">
        {_inertial(obj)}
{geoms}
      </body>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0" name="bottom_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 {top:.6f}" name="top_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="{radius:.6f} 0 0" name="horizontal_radius_site"/>
    </body>
  </worldbody>
</mujoco>
"""


def _inertial(obj: ObjectModel) -> str:
    """``<inertial>`` with full precision: MuJoCo diagonalises ``fullinertia`` (ixx iyy izz ixy ixz iyz)."""
    J = obj.inertia
    full = [J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]
    return (f'<inertial pos="{_vec(obj.center_of_mass, 17)}" mass="{float(obj.mass):.17g}" '
            f'fullinertia="{_vec(full, 17)}"/>')


def _geom(part: Part, obj: ObjectModel) -> str:
    if isinstance(part, BoxPart):
        shape = f'type="box" pos="{_vec(part.center)}" size="{_vec(part.half_size)}"'
    elif isinstance(part, CylinderPart):
        shape = f'type="cylinder" pos="{_vec(part.center)}" size="{part.radius:.6f} {part.half_height:.6f}"'
    else:
        raise TypeError(f"part {part.name!r}: no MuJoCo geom for {type(part).__name__}")
    # identity rotations are left out so axis-aligned objects keep their former MJCF text
    if not np.array_equal(part.rotation, np.eye(3)):
        shape += f' quat="{_vec(quat_wxyz_from_matrix(part.rotation), 17)}"'
    return (f'        <geom name="{part.name}" {shape} '
            f'density="{obj.density:.6f}" friction="{obj.friction} 0.005 0.0001" condim="4" '
            f'solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.55 0.38 0.22 1" group="0"/>')


def _vec(v, digits: int = 0) -> str:
    """Space-separated numbers: fixed 6 decimals (µm) for geometry, ``digits`` significant if given."""
    return " ".join(f"{float(x):.{digits}g}" if digits else f"{float(x):.6f}" for x in v)


def make_robosuite_object(obj: ObjectModel, name: str = "target") -> MujocoXMLObject:
    """Build the robosuite object (robosuite reads objects from files, hence the temp file)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "object.xml"
        path.write_text(object_mjcf(obj))
        return MujocoXMLObject(str(path), name=name, joints=[{"type": "free", "damping": "0.0"}],
                               obj_type="all", duplicate_collision_geoms=False)
