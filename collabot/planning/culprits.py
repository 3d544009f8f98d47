"""Which robots a planning failure involves, read from the names in its collision report.

The planner's fallback over grasp sets skips every set that holds all the grasps a failure
depended on (``StageFailure.culprits``): an IK solution whose gripper meets the object, or two
bases that meet, fails again in any set that keeps those grasps. Collisions are reported by geom
name, and robosuite names every robot's geoms with its index (``robot1_forearm_col``,
``mobilebase0_g0_col``, ``gripper1_right_hand_collision``); the floor obstacles name the parked
bases ``robot <i>``.
"""

from __future__ import annotations

import re

_NAMED = re.compile(r"\b(?:robot|mobilebase|gripper)(\d+)_|\brobot (\d+)\b")


def robots_named(text: str) -> tuple[int, ...]:
    """The robot indices ``text`` names, sorted, each once."""
    return tuple(sorted({int(a or b) for a, b in _NAMED.findall(text)}))


def involving(robot: int, text: str) -> tuple[int, ...]:
    """``robot`` and every robot ``text`` names (what a failure of ``robot`` against them depends on)."""
    return tuple(sorted({robot, *robots_named(text)}))
