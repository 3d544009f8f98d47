"""Load-time checks that every scene a task can draw fits the room.

``sample_scene`` draws the goal, the path obstacles and the fixture from ranges; a goal beyond a
wall or a box on the object's start would only show as a failed episode after its perception and
planning ran. These checks bound each element over the whole of its ranges (the largest object
the ranges admit, the farthest goal, every direction) and refuse the task when one draw could
cross a wall or overlap another element, so they may refuse a task whose every actual draw would
have fitted, never the reverse.

Footprints are horizontal. Positions are relative to the start p_init: the goal is ``t·u(d)``
(translate ``t``, direction ``d``), obstacle k is ``R(d)·(along·t, lateral)``, the fixture is the
goal plus ``s·f`` (``f`` the goal's forward axis, fixed since the goal's yaw is). Distances
between elements compare their centres with the radii of circles that hold their footprints.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from collabot.options import FieldError, Range

if TYPE_CHECKING:
    from collabot.scene.options import PathObstacle, TaskConfig

ROOM_HALF_M = 4.0  # the 8 × 8 m room (collabot/sim/assets/room.xml): walls at x, y = ±4 m


def check_room(task: TaskConfig) -> None:
    """Refuse a task one of whose scenes could leave the room or overlap its own parts.

    Raises:
        FieldError: naming the field to change (``start.position_m``, ``motion.translate_m``,
            ``obstacles.<k>``, ``fixture``).
    """
    bounds = task.object.largest_bounds()
    start = np.array(task.start.position_m, dtype=float)
    start_box = _start_footprint(task, bounds)
    _inside(start + start_box, "start.position_m", "the object at the start")
    start_radius = float(np.max(np.linalg.norm(_corners(start_box), axis=1)))
    goal_radius = _goal_radius(task, bounds)
    motion = task.motion
    goals = _centres_box(1.0, 0.0, motion.translate_m, motion.direction_deg)
    _inside(start + goals + goal_radius * np.array([[-1.0], [1.0]]), "motion.translate_m",
            f"the object at the goal (up to {goal_radius:.2f} m around its centre)")
    for k, obstacle in enumerate(task.obstacles):
        _check_obstacle(task, k, obstacle, start, start_radius, goal_radius)
    if task.fixture is not None:
        _check_fixture(task, bounds, start, goals, start_radius)


def _start_footprint(task: TaskConfig, bounds: np.ndarray) -> np.ndarray:
    """(2, 2) lower and upper corner [m] of the footprint at p_init, relative to it.

    Tipped over its −y foot line (``tilted_start``), no point moves further from that line than its
    distance from it, at most ``hypot(depth, height)``, and only towards −y; the support block
    stands under the tipped part, at most its own size beyond it.
    """
    lower, upper = bounds[0, :2].copy(), bounds[1, :2].copy()
    if task.start.tilt_deg.high > 0:
        block_x, block_y = task.start.support_block_m
        reach = float(np.hypot(upper[1] - lower[1], bounds[1, 2]))
        lower -= (block_x / 2, reach + block_y)
        upper[0] += block_x / 2
    return np.array([lower, upper])


def _goal_radius(task: TaskConfig, bounds: np.ndarray) -> float:
    """Radius [m] of a circle about the goal's centre holding the footprint at any yaw.

    A flipped goal (``flipped_goal``) is laid on its side and moved so the centre of its outline's
    bounding box is where the upright outline's was. Points within r of a centre have a bounding
    box whose centre is within √2·r of it: the upright outline's centre is within √2 × its radius
    of the goal's, and the laid-down object within √2 × half the box's diagonal of its own.
    """
    radius = float(np.max(np.linalg.norm(_corners(bounds[:, :2]), axis=1)))
    if not task.motion.flip_deg:
        return radius
    return float(np.sqrt(2.0)) * (radius + float(np.linalg.norm(bounds[1] - bounds[0])) / 2)


def _check_obstacle(task: TaskConfig, k: int, obstacle: PathObstacle, start: np.ndarray, start_radius: float,
                    goal_radius: float) -> None:
    """Obstacle ``k`` inside the room, clear of the object at the start, at the goal, and of the obstacles before it."""
    motion, where = task.motion, f"obstacles.{k}"
    half = np.array(obstacle.half_size_m[:2])
    centres = _centres_box(obstacle.along, obstacle.lateral_m, motion.translate_m, motion.direction_deg)
    _inside(start + centres + np.array([-half, half]), where, "the box")
    radius = float(np.linalg.norm(half))
    _apart(_nearest(obstacle.along, obstacle.lateral_m, motion.translate_m), start_radius + radius, where,
           "the object's start")
    _apart(_nearest(obstacle.along - 1.0, obstacle.lateral_m, motion.translate_m), goal_radius + radius, where,
           "the object at the goal")
    for j, other in enumerate(task.obstacles[:k]):
        distance = _nearest(obstacle.along - other.along, obstacle.lateral_m - other.lateral_m, motion.translate_m)
        _apart(distance, radius + float(np.linalg.norm(other.half_size_m[:2])), where, f"obstacles.{j}")


def _check_fixture(task: TaskConfig, bounds: np.ndarray, start: np.ndarray, goals: np.ndarray,
                   start_radius: float) -> None:
    """The fixture table (``fixture_boxes``) inside the room, clear of the object's start and of every obstacle.

    Its centre is ``s`` beyond the goal along the goal's forward axis: the object's front (0 up to
    the largest object's), the clearance and half the table's width.
    """
    fixture, motion = task.fixture, task.motion
    yaw = np.deg2rad(motion.yaw_deg.low)  # one multiple of 90° (TaskConfig)
    forward, side = np.array([-np.sin(yaw), np.cos(yaw)]), np.array([np.cos(yaw), np.sin(yaw)])
    length, width = fixture.top_length_m.high, fixture.top_width_m.high
    near = fixture.clearance_m.low + fixture.top_width_m.low / 2
    far = float(bounds[1, 1]) + fixture.clearance_m.high + width / 2
    half = np.abs(side) * length / 2 + np.abs(forward) * width / 2
    reach = np.array([np.minimum(near * forward, far * forward), np.maximum(near * forward, far * forward)])
    _inside(start + goals + reach + np.array([-half, half]), "fixture", "the fixture table")
    radius = float(np.linalg.norm(half))
    heading = float(np.degrees(np.arctan2(forward[1], forward[0])))
    # fixture − start = t·u(d) + s·f: the angle between t·u(d) and −s·f is d − (heading + 180°)
    turn = (motion.direction_deg.low - heading - 180.0, motion.direction_deg.high - heading - 180.0)
    gap = _least_difference((motion.translate_m.low, motion.translate_m.high), (near, far), turn)
    _apart(gap, start_radius + radius, "fixture", "the object's start")
    for k, obstacle in enumerate(task.obstacles):
        # obstacle − fixture = R(d)·((along − 1)·t, lateral) − s·f
        lows, highs = (_offset(obstacle.along - 1.0, obstacle.lateral_m, t) for t in
                       (motion.translate_m.low, motion.translate_m.high))
        phases = [float(np.degrees(np.arctan2(v[1], v[0] + 0.0))) for v in (lows, highs)]
        turn = (motion.direction_deg.low + min(phases) - heading, motion.direction_deg.high + max(phases) - heading)
        lengths = sorted((float(np.linalg.norm(lows)), float(np.linalg.norm(highs))))
        gap = _least_difference((lengths[0], lengths[1]), (near, far), turn)
        _apart(gap, radius + float(np.linalg.norm(obstacle.half_size_m[:2])), f"obstacles.{k}", "the fixture table")


def _offset(along: float, lateral: float, translate: float) -> np.ndarray:
    """The element's offset from p_init for a path along +x: ``along`` of the way, ``lateral`` to the left."""
    return np.array([along * translate, lateral])


def _centres_box(along: float, lateral: float, translate: Range, direction_deg: Range) -> np.ndarray:
    """(2, 2) lower and upper corner of ``R(d)·(along·t, lateral)`` over every t and d of the ranges.

    Each coordinate is linear in t, so its extremes are at t's ends; for each end the offset turns
    on an arc, whose extremes are at the arc's ends and where it crosses an axis.
    """
    arcs = [_arc_box(_offset(along, lateral, t), (direction_deg.low, direction_deg.high))
            for t in (translate.low, translate.high)]
    return np.array([np.minimum(*(a[0] for a in arcs)), np.maximum(*(a[1] for a in arcs))])


def _arc_box(vector: np.ndarray, turn_deg: tuple[float, float]) -> np.ndarray:
    """(2, 2) lower and upper corner of ``vector`` turned by every angle in ``turn_deg`` [°]."""
    phase = float(np.degrees(np.arctan2(vector[1], vector[0])))
    low = turn_deg[0] + phase
    high = min(turn_deg[1] + phase, low + 360.0)  # beyond a full turn nothing new is reached
    angles = np.deg2rad(np.r_[low, high, 90.0 * np.arange(np.ceil(low / 90.0), np.floor(high / 90.0) + 1)])
    points = float(np.linalg.norm(vector)) * np.c_[np.cos(angles), np.sin(angles)]
    return np.array([points.min(axis=0), points.max(axis=0)])


def _nearest(along: float, lateral: float, translate: Range) -> float:
    """Least length of ``(along·t, lateral)`` over t ≥ 0 in ``translate``: the distance of two
    elements placed on the same path, whatever its direction."""
    return float(np.hypot(along * translate.low, lateral))


def _least_difference(lengths: tuple[float, float], offsets: tuple[float, float],
                      turn_deg: tuple[float, float]) -> float:
    """Least ``|a − b|`` for ``|a|`` in ``lengths``, ``|b|`` in ``offsets`` and the angle from b to a in ``turn_deg``.

    ``|a − b|² = ρ² + s² − 2ρs·cos θ`` is least at the largest cos θ of the angles, and for that
    cosine a convex quadratic in (ρ, s), whose least value on the rectangle lies at a corner or
    where one of them is fixed at an end and the other at its best value, ``c`` times the first.
    """
    cosine = _largest_cosine(turn_deg)
    candidates = [(rho, s) for rho in lengths for s in offsets]
    candidates += [(float(np.clip(cosine * s, *lengths)), s) for s in offsets]
    candidates += [(rho, float(np.clip(cosine * rho, *offsets))) for rho in lengths]
    squares = [rho**2 + s**2 - 2 * rho * s * cosine for rho, s in candidates]
    return float(np.sqrt(max(min(squares), 0.0)))


def _largest_cosine(turn_deg: tuple[float, float]) -> float:
    """The largest cosine of the angles in ``turn_deg`` [°]: 1 when it holds a multiple of 360°."""
    low, high = turn_deg
    if np.floor(high / 360.0) * 360.0 >= low:
        return 1.0
    return float(max(np.cos(np.deg2rad(low)), np.cos(np.deg2rad(high))))


def _corners(box: np.ndarray) -> np.ndarray:
    """The four corners of the (2, 2) box ``[[x0, y0], [x1, y1]]``."""
    return np.array([[box[i, 0], box[j, 1]] for i in (0, 1) for j in (0, 1)])


def _inside(box: np.ndarray, where: str, what: str) -> None:
    """Refuse a (2, 2) world box [m] that crosses a wall."""
    if np.any(np.abs(box) > ROOM_HALF_M):
        (x0, y0), (x1, y1) = box
        raise FieldError(where, f"{what} can reach x {x0:.2f}..{x1:.2f} m, y {y0:.2f}..{y1:.2f} m, beyond the "
                                f"walls of the {2 * ROOM_HALF_M:g} × {2 * ROOM_HALF_M:g} m room at ±{ROOM_HALF_M:g} m")


def _apart(distance: float, needed: float, where: str, other: str) -> None:
    """Refuse two elements whose centres can come closer than their footprints' radii allow."""
    if distance < needed:
        raise FieldError(where, f"can overlap {other}: their centres can come within {distance:.2f} m, "
                                f"their footprints need {needed:.2f} m")
