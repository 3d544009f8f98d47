"""What a base must keep clear of on the floor: one model for grasp IK and stage 1.

The object's parts (their floor rectangles at p_init), the scene's fixed boxes (obstacles, a
support block, a fixture) and the other robots' bases (discs round their pivots). Grasp IK
refuses a base placement that stage 1 could not drive to with the same numbers, so a grasp set is
not accepted only for its base route to fail later, and both name what is in the way.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from collabot.planning.base_route import CLEARANCE, FOOTPRINT_RADIUS, FloorObstacles
from collabot.scene import Scene

OTHER_ROBOT_RADIUS = 0.45  # [m] disc of a parked robot's base as seen by the one that moves
CARRIED_BASE_RADIUS_M = 0.45  # [m] each base's disc, round its yaw pivot, in stage 2's carried outline
BASE_GOAL_CLEARANCE = FOOTPRINT_RADIUS + CLEARANCE
"""[m] the clearance stage 1's floor route needs at a base's goal pivot (``plan_floor_route``)."""


def object_footprint(parts, T_w_o: np.ndarray) -> np.ndarray:
    """(B, 5) floor rectangles of an object's parts at pose ``T_w_o`` (upright objects).

    Each rectangle is the part's object-frame bounding box turned by the object's yaw, so
    cylinders and rotated boards are covered too (exactly the box itself for an axis-aligned box).
    """
    yaw = float(np.arctan2(T_w_o[1, 0], T_w_o[0, 0]))
    boxes = []
    for part in parts:
        center = T_w_o[:3, :3] @ part.center + T_w_o[:3, 3]
        half = part.half_extents
        boxes.append([center[0], center[1], half[0], half[1], yaw])
    return np.array(boxes)


def scene_floor_obstacles(scene: Scene, other_pivots: Mapping[int, np.ndarray]) -> FloorObstacles:
    """The object at p_init, the scene's boxes and the bases of ``other_pivots`` ({robot: (2,) pivot})."""
    parts = object_footprint(scene.object.parts, scene.T_w_init)
    discs = [[p[0], p[1], OTHER_ROBOT_RADIUS] for p in other_pivots.values()]
    names = ("the object",) * len(parts) + tuple(b.name for b in scene.obstacles) \
        + tuple(f"robot {j}" for j in other_pivots)
    return FloorObstacles(np.concatenate([parts, box_footprints(scene)]), np.reshape(discs, (-1, 3)), names)


def box_footprints(scene: Scene) -> np.ndarray:
    """(B, 5) floor rectangles of the scene's fixed boxes (obstacles, a support block, a fixture)."""
    return np.reshape([[b.center[0], b.center[1], b.half_size[0], b.half_size[1], 0.0] for b in scene.obstacles],
                      (-1, 5))
