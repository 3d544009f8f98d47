"""Where each robot's base will stand for a grasp set, judged before IK: the selectors rank sets
whose bases stage 1 can park first.

A base stands ``standoff`` behind its grip point along the approach, or outside the object for a
pinch from above (``reach_direction``): the first place grasp IK tries. A set is admissible when
every base keeps stage 1's clearance from the object, the scene's boxes and the walls, and from
each other base (``collabot.planning.floor_obstacles``), less a tolerance for the stand-offs and
headings IK may still try. The check is the same model IK and stage 1 apply, so a set ranked
first is rarely refused later for where its bases stand.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

from collabot.grasping import Candidate
from collabot.planning.floor_obstacles import BASE_GOAL_CLEARANCE, OTHER_ROBOT_RADIUS, scene_floor_obstacles
from collabot.scene import Scene

PLACEMENT_TOLERANCE_M = 0.05


# an approach steeper than this (its horizontal part below sin 17°) comes from above: a crate's wall
MIN_HORIZONTAL_APPROACH = 0.3


def comes_from_above(approach_w: np.ndarray) -> bool:
    """Whether a pinch approaching along ``approach_w`` (world) comes down from above."""
    return float(np.linalg.norm(approach_w[:2])) < MIN_HORIZONTAL_APPROACH


def reach_direction(grip_w: np.ndarray, approach_w: np.ndarray, T_w_o: np.ndarray) -> np.ndarray:
    """(2,) unit horizontal direction from a grasp's base to its grip point ``grip_w`` (world).

    Along the approach when it is near horizontal (a rim pinch); for a pinch from above, from the
    grip point towards the object's centre, so that the base stands outside the object reaching in
    over its edge.
    """
    flat = np.asarray(approach_w[:2], dtype=float)
    if comes_from_above(approach_w):
        flat = T_w_o[:2, 3] - np.asarray(grip_w[:2], dtype=float)
    return flat / max(float(np.linalg.norm(flat)), 1e-9)


def base_position(candidate: Candidate, T_w_o: np.ndarray, standoff_m: float) -> np.ndarray:
    """(2,) where the base stands for ``candidate`` on the object at ``T_w_o`` (world, metres)."""
    T_w_g = T_w_o @ candidate.grasp.T_o_g
    flat = reach_direction(T_w_g[:3, 3], T_w_o[:3, :3] @ candidate.grasp.approach, T_w_o)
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
