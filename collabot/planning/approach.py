"""Stage 1 (basic): each robot in turn drives around the object to its grasp.

The base follows a ring around the object (radially out to the ring, along the arc in
whichever direction keeps clear of the other robots, radially in), with the arm at home; then
the arm moves to the pre-grasp in joint space and straight in along the approach axis.
Sequential order as in the paper; every waypoint is collision-checked on the model.
"""

from __future__ import annotations

import numpy as np

from collabot.errors import StageFailure
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import solve_ik

BASE_CLEARANCE = 0.9  # [m] minimum distance between base centres along a path


def ring_path(start_xy: np.ndarray, goal_xy: np.ndarray, center: np.ndarray, radius: float,
              direction: int, step: float = 0.1) -> np.ndarray:
    """(K, 2) base positions: radially to the ring, along it (``direction`` ±1), radially to the goal."""
    def bearing(p: np.ndarray) -> float:
        return float(np.arctan2(p[1] - center[1], p[0] - center[0]))

    a0, a1 = bearing(start_xy), bearing(goal_xy)
    sweep = (a1 - a0) % (2 * np.pi)
    if direction < 0:
        sweep -= 2 * np.pi
    points = [_line(start_xy, center + radius * _unit(a0), step)]
    arc_steps = max(int(abs(sweep) * radius / step), 1)
    angles = a0 + np.linspace(0.0, sweep, arc_steps + 1)[1:]
    points.append(center + radius * np.column_stack([np.cos(angles), np.sin(angles)]))
    points.append(_line(center + radius * _unit(a1), goal_xy, step)[1:])
    return np.concatenate(points, axis=0)


def _unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


def _line(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    count = max(int(np.linalg.norm(b - a) / step), 1)
    return a + np.linspace(0.0, 1.0, count + 1)[:, None] * (b - a)


def plan_base_route(
    ctx: PlanningContext, i: int, goal_q: np.ndarray, others_xy: np.ndarray, center: np.ndarray, radius: float
) -> np.ndarray:
    """(K, 3) base joint waypoints for robot ``i`` from its current base to ``goal_q``'s base.

    Raises:
        StageFailure: ``planning_stage1`` when both ring directions pass too close to another robot.
    """
    start_w = ctx.base_world(i, ctx.q_home[i][:3])
    goal_w = ctx.base_world(i, goal_q[:3])
    for grow in (0.0, 0.4, 0.8):
        for direction in (1, -1):
            xy = ring_path(start_w[:2], goal_w[:2], center, radius + grow, direction)
            if len(others_xy) and np.min(np.linalg.norm(xy[:, None] - others_xy[None], axis=2)) < BASE_CLEARANCE:
                continue
            length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))])
            yaw = start_w[2] + (length / max(length[-1], 1e-9)) * _wrap(goal_w[2] - start_w[2])
            return np.array([ctx.base_joints(i, np.array([x, y, a])) for (x, y), a in zip(xy, yaw, strict=True)])
    raise StageFailure("planning_stage1", f"robot {i}: every ring route passes within {BASE_CLEARANCE} m of a robot")


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def unwrap_base(q_base: np.ndarray) -> np.ndarray:
    """Make the yaw column continuous along a (K, 3) base path."""
    out = q_base.copy()
    out[:, 2] = np.unwrap(out[:, 2])
    return out


def cartesian_approach(ctx: PlanningContext, config: GraspConfiguration, steps: int = 10) -> np.ndarray:
    """(steps, n) joints moving the grip site straight from the pre-grasp to the grasp."""
    kin = ctx.robots[config.robot]
    kin.set(ctx.data, config.q_pregrasp)
    start = kin.site_pose(ctx.data)
    q = config.q_pregrasp.copy()
    path = []
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        T = config.T_w_site.copy()
        T[:3, 3] = (1 - s) * start[:3, 3] + s * config.T_w_site[:3, 3]
        result = solve_ik(kin, ctx.data, T, q, q_posture=config.q_grasp, posture_weights=kin.weights(1.0, 1.0))
        if not result.converged:
            raise StageFailure("planning_stage1", f"robot {config.robot}: straight-line approach left the workspace")
        q = result.q
        path.append(q)
    path[-1] = config.q_grasp
    return np.array(path)
