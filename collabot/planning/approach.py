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
from collabot.planning.culprits import involving
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import solve_ik


def plan_base_route(ctx: PlanningContext, i: int, q_base_start: np.ndarray, q_base_goal: np.ndarray,
                    obstacles: FloorObstacles) -> np.ndarray:
    """(K, 3) base joints of robot ``i`` along a collision-free floor route to its grasp base pose.

    Args:
        q_base_start / q_base_goal: (3,) base joints at the two ends (goal yaw may be unwrapped).
        obstacles: the object, the scene's boxes and the other robots, parked while this one moves
            (``collabot.planning.floor_obstacles.scene_floor_obstacles``).

    Raises:
        StageFailure: ``planning_stage1`` naming the robot and what blocks it.
    """
    start, goal = ctx.pivot_world(i, q_base_start), ctx.pivot_world(i, q_base_goal)
    try:
        route = plan_floor_route(start, goal, obstacles)
    except StageFailure as failure:
        # a blocked goal is its grasp's doing (and the blocker's); an unreachable one may not be
        blocked = "blocked" in failure.reason
        raise StageFailure(failure.category, f"robot {i}: {failure.reason}",
                           robots=involving(i, failure.reason) if blocked else ()) from None
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
    x0_yaw = ctx.base_mounts[i][2]
    yaw_start, yaw_goal = x0_yaw + q_base_start[2], x0_yaw + q_base_goal[2]
    yaws = yaw_start + (length / max(length[-1], 1e-9)) * (yaw_goal - yaw_start)
    path = np.array([ctx.base_joints_at_pivot(i, p, a) for p, a in zip(route, yaws, strict=True)])
    path[-1] = q_base_goal
    return path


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
            raise StageFailure("planning_stage1", f"robot {config.robot}: straight-line approach left the workspace",
                               robots=(config.robot,))
        q = result.q
        path.append(q)
    path[-1] = config.q_grasp
    return np.array(path)
