"""MJCF of an ObjectModel as a robosuite object: one free body of box geoms, uniform density."""

from __future__ import annotations

import tempfile
from pathlib import Path

from robosuite.models.objects import MujocoXMLObject

from collabot.objects import ObjectModel


def object_mjcf(obj: ObjectModel) -> str:
    """The object's MJCF text; MuJoCo derives mass and inertia from the geoms' density."""
    geoms = "\n".join(
        f'        <geom name="{part.name}" type="box" pos="{_vec(part.center)}" size="{_vec(part.half_size)}" '
        f'density="{obj.density:.6f}" friction="{obj.friction} 0.005 0.0001" condim="4" '
        f'solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.55 0.38 0.22 1" group="0"/>'
        for part in obj.parts
    )
    top = max(part.center[2] + part.half_size[2] for part in obj.parts)
    radius = max(abs(part.center[0]) + part.half_size[0] for part in obj.parts)
    return f"""<mujoco model="{obj.id}">
  <worldbody>
    <body>
      <body name="object">
{geoms}
      </body>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 0" name="bottom_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="0 0 {top:.6f}" name="top_site"/>
      <site rgba="0 0 0 0" size="0.005" pos="{radius:.6f} 0 0" name="horizontal_radius_site"/>
    </body>
  </worldbody>
</mujoco>
"""


def _vec(v) -> str:
    return " ".join(f"{float(x):.6f}" for x in v)


def make_robosuite_object(obj: ObjectModel, name: str = "target") -> MujocoXMLObject:
    """Build the robosuite object (robosuite reads objects from files, hence the temp file)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "object.xml"
        path.write_text(object_mjcf(obj))
        return MujocoXMLObject(str(path), name=name, joints=[{"type": "free", "damping": "0.0"}],
                               obj_type="all", duplicate_collision_geoms=False)
