"""Stage 2 (basic): a straight object path and the closed-chain joint paths that follow it.

The object lifts, moves in a straight line while turning about z, and is put down. Each
robot's grip-site target is the object pose times its fixed grasp transform, so the grippers'
relative poses stay constant by construction; IK tracks the targets waypoint by waypoint with
the arm pulled towards its grasp posture (the base does the travelling). The achieved
closed-chain error is measured from forward kinematics, not assumed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collabot.errors import StageFailure
from collabot.geometry import (
    angle_between_rotations,
    invert_transform,
    make_transform,
    rotation_about_z,
    rotation_from_vector,
    rotation_vector,
    yaw_of,
)
from collabot.planning.context import PlanningContext
from collabot.planning.culprits import robots_named
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import solve_ik


@dataclass(frozen=True)
class ObjectPath:
    """Object poses (K, 4, 4) per segment: ``lift``, ``move``, ``lower``."""

    lift: np.ndarray
    move: np.ndarray
    lower: np.ndarray


def plan_object_path(T_w_init: np.ndarray, T_w_end: np.ndarray, lift: float, step: float) -> ObjectPath:
    """Straight object path: up by ``lift`` [m], translate + rotate about z, down by ``lift``.

    Args:
        step: spacing [m] of waypoints (rotation counts 1 rad as 0.5 m).
    """
    up = np.array([0.0, 0.0, lift])
    start_yaw, end_yaw = yaw_of(T_w_init[:3, :3]), yaw_of(T_w_end[:3, :3])
    d_yaw = (end_yaw - start_yaw + np.pi) % (2 * np.pi) - np.pi
    distance = np.linalg.norm(T_w_end[:2, 3] - T_w_init[:2, 3]) + 0.5 * abs(d_yaw)

    def vertical(T: np.ndarray, sign: float) -> np.ndarray:
        count = max(int(lift / step), 1)
        return np.array([make_transform(T[:3, :3], T[:3, 3] + sign * s * up) for s in np.linspace(0, 1, count + 1)[1:]])

    count = max(int(distance / step), 1)
    move = []
    for s in np.linspace(0.0, 1.0, count + 1)[1:]:
        R = rotation_about_z(start_yaw + s * d_yaw)
        p = (1 - s) * T_w_init[:3, 3] + s * T_w_end[:3, 3] + up
        move.append(make_transform(R, p))
    top = make_transform(T_w_end[:3, :3], T_w_end[:3, 3] + up)
    return ObjectPath(lift=vertical(T_w_init, 1.0), move=np.array(move), lower=vertical(top, -1.0))


TURN_CLEARANCE_M = 0.03  # [m] extra floor clearance mid-turn, so nothing drags while it turns over


def plan_turnover_path(vertices_o: np.ndarray, T_w_init: np.ndarray, T_w_end: np.ndarray, lift: float,
                       step: float, pivot_o: np.ndarray) -> ObjectPath:
    """Object path for a start or goal that is not level (tipped onto a block, laid on its back).

    Up by ``lift``, then the orientation turns along the geodesic (constant angular velocity)
    about ``pivot_o`` (object frame; the grasps' centroid, so the grippers move least) while that
    point moves in a straight line, raised wherever the turning object would reach lower than
    ``lift`` (plus ``TURN_CLEARANCE_M`` mid-turn) above the floor; then down onto the goal.

    Args:
        vertices_o: (V, 3) the object's mesh vertices in its frame (for the floor clearance).
    """
    up = np.array([0.0, 0.0, lift])
    axis_angle = rotation_vector(T_w_init[:3, :3].T @ T_w_end[:3, :3])
    start = T_w_init[:3, :3] @ pivot_o + T_w_init[:3, 3] + up
    end = T_w_end[:3, :3] @ pivot_o + T_w_end[:3, 3] + up
    distance = np.linalg.norm(end - start) + 0.5 * np.linalg.norm(axis_angle)
    low_start, low_end = (float(np.min(vertices_o @ T[2, :3]) + T[2, 3]) for T in (T_w_init, T_w_end))
    count = max(int(distance / step), 1)
    move = []
    for s in np.linspace(0.0, 1.0, count + 1)[1:]:
        R = T_w_init[:3, :3] @ rotation_from_vector(s * axis_angle)
        T = make_transform(R, (1 - s) * start + s * end - R @ pivot_o)
        lowest = float(np.min(vertices_o @ R[2]) + T[2, 3])
        needed = (1 - s) * low_start + s * low_end + lift + TURN_CLEARANCE_M * np.sin(np.pi * s)
        T[2, 3] += max(0.0, needed - lowest)
        move.append(T)
    straight = plan_object_path(T_w_init, T_w_end, lift, step)
    return ObjectPath(lift=straight.lift, move=np.array(move), lower=straight.lower)


def follow_object_path(
    ctx: PlanningContext, configs: list[GraspConfiguration], q_start: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """(K, N, n) joints that keep every grip site at ``T_w_o(k) @ T_o_site`` along (K, 4, 4) poses.

    Raises:
        StageFailure: ``planning_stage2`` if a target is unreachable or a waypoint collides.
    """
    q = q_start.copy()
    path = np.zeros((len(poses), len(configs), q.shape[1]))
    for k, T_w_o in enumerate(poses):
        for c in configs:
            result = solve_ik(ctx.robots[c.robot], ctx.data, T_w_o @ c.T_o_site, q[c.robot], q_posture=c.q_grasp,
                              max_iterations=100)
            if not result.converged:
                raise StageFailure("planning_stage2", f"robot {c.robot} cannot follow the object at waypoint {k}",
                                   pose=T_w_o, robots=(c.robot,))
            q[c.robot] = result.q
        hits = ctx.collisions(q, T_w_o, grasping=True)
        if hits:
            raise StageFailure("planning_stage2", f"collision at object waypoint {k}: {hits[0]}", pose=T_w_o,
                               robots=robots_named(hits[0]))
        path[k] = q
    return path


def closed_chain_error(ctx: PlanningContext, path: np.ndarray) -> tuple[float, float]:
    """Largest drift of every gripper's pose relative to robot 0's along a (K, N, n) path.

    Returns:
        (position drift [m], rotation drift [rad]) against the relative poses at the first waypoint.
    """
    if path.shape[1] < 2:
        return 0.0, 0.0
    reference = _relative_poses(ctx, path[0])
    worst_p = worst_r = 0.0
    for q in path:
        for T_ref, T in zip(reference, _relative_poses(ctx, q), strict=True):
            worst_p = max(worst_p, float(np.linalg.norm(T[:3, 3] - T_ref[:3, 3])))
            worst_r = max(worst_r, angle_between_rotations(T[:3, :3], T_ref[:3, :3]))
    return worst_p, worst_r


def _relative_poses(ctx: PlanningContext, q: np.ndarray) -> list[np.ndarray]:
    poses = []
    for kin, q_i in zip(ctx.robots, q, strict=True):
        kin.set(ctx.data, q_i)
        poses.append(kin.site_pose(ctx.data))
    T_0_w = invert_transform(poses[0])
    return [T_0_w @ T for T in poses[1:]]
