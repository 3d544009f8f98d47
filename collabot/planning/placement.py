"""Where each robot's base will stand for a grasp set, judged before IK: the selectors rank sets
whose bases stage 1 can park first.

A base stands ``standoff`` behind its grip point along the approach (the first place grasp IK
tries). A set is admissible when every base keeps stage 1's clearance from the object, the scene's
boxes and the walls, and from each other base (``collabot.planning.floor_obstacles``), less a
tolerance for the stand-offs and headings IK may still try. The check is the same model IK and
stage 1 apply, so a set ranked first is rarely refused later for where its bases stand.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

from collabot.grasping import Candidate
from collabot.planning.floor_obstacles import BASE_GOAL_CLEARANCE, OTHER_ROBOT_RADIUS, scene_floor_obstacles
from collabot.scene import Scene

PLACEMENT_TOLERANCE_M = 0.05


def base_position(candidate: Candidate, T_w_o: np.ndarray, standoff_m: float) -> np.ndarray:
    """(2,) where the base stands for ``candidate`` on the object at ``T_w_o`` (world, metres)."""
    T_w_g = T_w_o @ candidate.grasp.T_o_g
    approach = T_w_o[:3, :3] @ candidate.grasp.approach
    flat = approach[:2] / max(float(np.linalg.norm(approach[:2])), 1e-9)
    return T_w_g[:2, 3] - standoff_m * flat


def admissible_placements(scene: Scene, candidates: Sequence[Candidate],
                          standoff_m: float) -> Callable[[Sequence[Candidate]], bool]:
    """A predicate on label sets of ``candidates``: can every base of the set be parked there?"""
    floor = scene_floor_obstacles(scene, {})
    bases = {c.label: base_position(c, scene.T_w_init, standoff_m) for c in candidates}
    clear = {label: floor.nearest(xy)[0] >= BASE_GOAL_CLEARANCE - PLACEMENT_TOLERANCE_M
             for label, xy in bases.items()}
    apart = BASE_GOAL_CLEARANCE + OTHER_ROBOT_RADIUS - PLACEMENT_TOLERANCE_M

    def admissible(subset: Sequence[Candidate]) -> bool:
        return all(clear[c.label] for c in subset) and all(
            np.linalg.norm(bases[a.label] - bases[b.label]) >= apart for a, b in itertools.combinations(subset, 2))

    return admissible
