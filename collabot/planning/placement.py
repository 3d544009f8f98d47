"""Where each robot's base will stand for a grasp set, judged before IK: the selectors rank sets
whose bases stage 1 can park first.

A base stands ``standoff`` behind its grip point along the approach, or outside the object for a
pinch from above (``reach_direction``): the first place grasp IK tries; then shifted sideways,
the places IK tries next. A base fits where it keeps stage 1's clearance from the object, the
scene's boxes and the walls, and from each other base (``collabot.planning.floor_obstacles``),
less a tolerance for the stand-offs and headings IK may still try. Sets whose bases all fit
straight behind rank first, then those that fit with shifts. The check is the same model IK and
stage 1 apply, so a set ranked first is rarely refused later for where its bases stand.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from collabot.geometry import invert_transform
from collabot.grasping import Candidate
from collabot.planning.base_route import FloorObstacles
from collabot.planning.floor_obstacles import (
    BASE_GOAL_CLEARANCE,
    CARRIED_BASE_RADIUS_M,
    OTHER_ROBOT_RADIUS,
    box_footprints,
    scene_floor_obstacles,
)
from collabot.scene import Scene

PLACEMENT_TOLERANCE_M = 0.05
# [m] sideways shifts of a base from straight behind its grip point, in the order grasp IK tries
# them when no base straight behind works: on the generalisation benchmark's shelf every candidate
# lies on one board's front edge, at most 0.74 m apart, closer than stage 1 lets two bases stand
LATERAL_SHIFTS_M = (0.15, -0.15, 0.3, -0.3, 0.45, -0.45)
# [m] a base pivot's clearance from a box at the goal: stage 2 carries each base as a disc and
# refuses a goal where one overlaps a box; 0.1 m less for where IK may put the pivot (a shorter
# stand-off, another heading). On Table III's Align, 0.5 m (stage 1's number) refused a chair-side
# grasp whose set then planned and was carried (episode 6).
GOAL_CLEARANCE_M = CARRIED_BASE_RADIUS_M - 0.1
PlacementTiers = Callable[[np.ndarray], np.ndarray]  # (M, N) candidate labels -> (M,) tiers 0, 1, 2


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


def base_position(candidate: Candidate, T_w_o: np.ndarray, standoff_m: float, lateral_m: float = 0.0) -> np.ndarray:
    """(2,) where the base stands for ``candidate`` on the object at ``T_w_o`` (world, metres):
    ``standoff_m`` behind the grip point, and ``lateral_m`` to its left (as grasp IK shifts it)."""
    T_w_g = T_w_o @ candidate.grasp.T_o_g
    flat = reach_direction(T_w_g[:3, 3], T_w_o[:3, :3] @ candidate.grasp.approach, T_w_o)
    return T_w_g[:2, 3] - standoff_m * flat + lateral_m * np.array([-flat[1], flat[0]])


def goal_clearance(scene: Scene, places: np.ndarray) -> np.ndarray:
    """(M,) clearance [m] from the scene's boxes and the walls of base pivots ``places`` (M, 2) at
    p_init once the team has carried the object to p_end (infinite where that is not a rigid floor
    motion: a tipped start or a turned-over goal).

    The team keeps its formation while carrying, so a base stands at the goal where the object's
    floor motion takes it; a set whose base would stand in a box beside the goal (or in a wall) is
    refused by stage 2 however it is planned.
    """
    at_goal = _at_goal(scene, places)
    if at_goal is None or len(places) == 0:
        return np.full(len(places), np.inf)
    return _goal_floor(scene).clearance(at_goal)


def goal_nearest(scene: Scene, place: np.ndarray) -> tuple[float, str]:
    """``goal_clearance`` of one (2,) base pivot and the name of the box (or ``the wall``) it is
    nearest to at the goal, for grasp IK's refusals; (inf, "") where the carry is not a floor motion."""
    at_goal = _at_goal(scene, np.reshape(place, (1, 2)))
    return (float("inf"), "") if at_goal is None else _goal_floor(scene).nearest(at_goal[0])


def _at_goal(scene: Scene, places: np.ndarray) -> np.ndarray | None:
    """(M, 2) floor points ``places`` at p_init carried with the object to p_end, None when that is
    not a floor motion (a tipped start or a turned-over goal)."""
    if not (abs(scene.T_w_init[2, 2]) > 0.999 and abs(scene.T_w_end[2, 2]) > 0.999):
        return None
    motion = scene.T_w_end @ invert_transform(scene.T_w_init)
    return places @ motion[:2, :2].T + motion[:2, 3]


def _goal_floor(scene: Scene) -> FloorObstacles:
    return FloorObstacles(box_footprints(scene), np.zeros((0, 3)), tuple(b.name for b in scene.obstacles))


def placement_tiers(scene: Scene, candidates: Sequence[Candidate], standoff_m: float) -> PlacementTiers:
    """How well each label set of ``candidates`` can have its bases parked: a vectorised function
    of (M, N) label arrays giving (M,) tiers, 0 when every base fits straight behind its grip
    point (the first place grasp IK tries), 1 when it fits only with some bases shifted sideways by
    ``LATERAL_SHIFTS_M`` (the places IK tries next), 2 when it does not fit.

    A base fits where it keeps stage 1's clearance from the floor's obstacles and from the bases
    placed before it, and where the carry takes it at the goal from the scene's boxes and the walls
    (``goal_clearance``); shifted, each base in the set's order takes the first of its places that
    fits.
    """
    floor = scene_floor_obstacles(scene, {})
    shifts = (0.0, *LATERAL_SHIFTS_M)
    labels = np.array([c.label for c in candidates], dtype=int)
    row_of = np.full(int(labels.max(initial=-1)) + 1, -1)  # (no candidates: the selector refuses them)
    row_of[labels] = np.arange(len(labels))
    places = np.array([[base_position(c, scene.T_w_init, standoff_m, shift) for shift in shifts]
                       for c in candidates]).reshape(len(candidates), len(shifts), 2)
    flat = places.reshape(-1, 2)
    clear = ((floor.clearance(flat) >= BASE_GOAL_CLEARANCE - PLACEMENT_TOLERANCE_M)
             & (goal_clearance(scene, flat) >= GOAL_CLEARANCE_M)).reshape(len(candidates), len(shifts))
    apart2 = (BASE_GOAL_CLEARANCE + OTHER_ROBOT_RADIUS - PLACEMENT_TOLERANCE_M) ** 2

    def fits(rows: np.ndarray, choices: int) -> np.ndarray:
        """Whether every base of each row fits at the first of its first ``choices`` places that does."""
        ok = np.ones(len(rows), dtype=bool)
        chosen = np.zeros((len(rows), rows.shape[1], 2))
        for j in range(rows.shape[1]):
            free = clear[rows[:, j], :choices].copy()  # (M, choices)
            spots = places[rows[:, j], :choices]  # (M, choices, 2)
            for k in range(j):
                offset = spots - chosen[:, k, None]
                free &= offset[..., 0] ** 2 + offset[..., 1] ** 2 >= apart2
            first = np.argmax(free, axis=1)
            ok &= free[np.arange(len(rows)), first]
            chosen[:, j] = spots[np.arange(len(rows)), first]
        return ok

    def tiers(sets: np.ndarray) -> np.ndarray:
        rows = row_of[np.asarray(sets)]
        tier = np.where(fits(rows, 1), 0, 2)
        shifted = tier == 2
        tier[np.flatnonzero(shifted)[fits(rows[shifted], len(shifts))]] = 1
        return tier

    return tiers
