"""Stage 1 (basic): each robot in turn drives around the object to its grasp.

The base follows a shortest collision-free floor route (A* around the object and the parked
robots) with the arm at home; then the arm moves to the pre-grasp in joint space and straight
in along the approach axis. Sequential order as in the paper; arm moves are collision-checked
on the model.
"""

from __future__ import annotations

import numpy as np

from collabot.errors import StageFailure
from collabot.planning.base_route import FloorObstacles, plan_floor_route
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import solve_ik

OTHER_ROBOT_RADIUS = 0.45  # [m] disc of a parked robot's base as seen by the one that moves


def plan_base_route(ctx: PlanningContext, i: int, q_base_start: np.ndarray, q_base_goal: np.ndarray,
                    others: np.ndarray, object_boxes: np.ndarray) -> np.ndarray:
    """(K, 3) base joints of robot ``i`` along a collision-free floor route to its grasp base pose.

    Args:
        q_base_start / q_base_goal: (3,) base joints at the two ends (goal yaw may be unwrapped).
        others: (M, 2) pivots of the other robots, parked while this one moves.
        object_boxes: (B, 5) object footprint rectangles (cx, cy, half_x, half_y, yaw).
    """
    obstacles = FloorObstacles(object_boxes, np.column_stack([others.reshape(-1, 2),
                                                              np.full(len(others), OTHER_ROBOT_RADIUS)]))
    start, goal = ctx.pivot_world(i, q_base_start), ctx.pivot_world(i, q_base_goal)
    route = plan_floor_route(start, goal, obstacles)
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
    x0_yaw = ctx.base_mounts[i][2]
    yaw_start, yaw_goal = x0_yaw + q_base_start[2], x0_yaw + q_base_goal[2]
    yaws = yaw_start + (length / max(length[-1], 1e-9)) * (yaw_goal - yaw_start)
    path = np.array([ctx.base_joints_at_pivot(i, p, a) for p, a in zip(route, yaws, strict=True)])
    path[-1] = q_base_goal
    return path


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
