"""The whole motion plan of an episode: stage 1 (approach), grasp, stage 2 (carry), release."""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from collabot.config import PlanningOptions
from collabot.errors import StageFailure
from collabot.planning.approach import cartesian_approach, object_footprint, plan_base_route
from collabot.planning.carry import ObjectPath, closed_chain_error, follow_object_path, plan_object_path
from collabot.planning.context import PlanningContext
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import solve_ik
from collabot.planning.object_path import CarryProblem, ObjectPathOptions, plan_object_path_ompl
from collabot.planning.timing import JointLimits, builder_phase, time_shared_path
from collabot.planning.trajectory import MIN_JERK_PEAK, JointTrajectory, TrajectoryBuilder
from collabot.scene import Scene, StaticBox

ARM_CHECK_SAMPLES = 12


@dataclass(frozen=True)
class Plan:
    """Timed joint trajectory for all robots plus what the planner measured.

    Attributes:
        trajectory: every phase from the initial configuration to the retreat after release.
        closed_chain_position_error: largest planned gripper-to-gripper drift [m] while carrying.
        closed_chain_rotation_error: the same for orientation [rad].
        stage1_s / stage2_s: planning wall time [s] of the approach and of the carry.
    """

    trajectory: JointTrajectory
    closed_chain_position_error: float
    closed_chain_rotation_error: float
    stage1_s: float
    stage2_s: float


def plan_motion(
    ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], options: PlanningOptions,
    grip_close_s: float, settle_s: float,
) -> Plan:
    """Plan approach, grasp, carry and release for every robot.

    Raises:
        StageFailure: ``planning_stage1`` / ``planning_stage2`` with the reason.
    """
    started = time.perf_counter()
    configs = sorted(configs, key=lambda c: c.robot)
    failures: list[StageFailure] = []
    # the paper's sequential order first; if a parked robot blocks a route, the next order
    for order in itertools.permutations(range(len(configs))):
        try:
            builder, aligned = _plan_stage1(ctx, scene, configs, order)
            break
        except StageFailure as failure:
            if failure.category != "planning_stage1":
                raise
            failures.append(failure)
    else:
        raise failures[0]
    stage1 = time.perf_counter() - started

    started = time.perf_counter()
    # the trackers' integrators settle every gripper on its grasp before the fingers close: a
    # few millimetres of offset across a 3 cm slab leave one finger without contact
    builder.add_hold("align", 1.0)
    builder.add_hold("close", grip_close_s, grip=np.ones(len(configs)))
    builder.add_hold("settle", 0.5)
    q = builder.q_last.copy()
    path, carried = _plan_carry(ctx, scene, aligned, q, options)
    limits = [JointLimits.for_robot(kin) for kin in ctx.robots]
    for name, poses, segment in zip(("lift", "move", "lower"), (path.lift, path.move, path.lower), carried,
                                    strict=True):
        minimum = _object_duration(poses, options)
        if options.timing == "toppra":
            timed = time_shared_path(np.concatenate([q[None], segment]), limits, min_duration=minimum)
            builder.add_timed(name, *builder_phase(timed))
        else:
            builder.add_path(name, segment, min_duration=minimum)
        q = segment[-1].copy()
    position_error, rotation_error = closed_chain_error(ctx, np.concatenate(carried, axis=0))
    builder.add_hold("release", grip_close_s, grip=np.zeros(len(configs)))
    builder.add_path("retreat", _retreat(ctx, aligned, q, scene.T_w_end, options.pregrasp_offset_m))
    builder.add_hold("final", settle_s)
    stage2 = time.perf_counter() - started
    return Plan(builder.build(), position_error, rotation_error, stage1, stage2)


def _plan_carry(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], q: np.ndarray,
                options: PlanningOptions) -> tuple[ObjectPath, list[np.ndarray]]:
    """The object path and the (K, N, n) joint paths that follow it, segment by segment.

    Where a robot cannot follow the object (IK fails or it collides), that pose is marked
    collision-prone: a box is placed there and the object path replanned, at most
    ``stage2_replans`` times, before the stage fails.
    """
    blocked: list[StaticBox] = []
    for attempt in range(options.stage2_replans + 1):
        path = _object_path(scene, options, tuple(blocked))
        q_segment, carried = q.copy(), []
        try:
            for poses in (path.lift, path.move, path.lower):
                carried.append(follow_object_path(ctx, configs, q_segment, poses))
                q_segment = carried[-1][-1].copy()
        except StageFailure as failure:
            if failure.pose is None or options.object_path != "ompl" or attempt == options.stage2_replans:
                raise
            blocked.append(StaticBox(f"collision_prone{attempt}", np.r_[failure.pose[:2, 3], 0.5],
                                     np.array([0.1, 0.1, 0.5])))
            continue
        return path, carried
    raise AssertionError("unreachable: the last attempt returns or raises")


def _object_path(scene: Scene, options: PlanningOptions, blocked: tuple[StaticBox, ...]) -> ObjectPath:
    """OMPL's level carry around the scene's boxes (and the poses marked collision-prone), or the
    straight line. A tilted start is not level: it always takes the direct path (bringing it
    upright in place needs no detour)."""
    level = abs(scene.T_w_init[2, 2] - 1.0) < 1e-6
    if options.object_path == "straight" or not level:
        return plan_object_path(scene.T_w_init, scene.T_w_end, scene.lift_m, options.waypoint_step_m)
    problem = CarryProblem(scene.object, scene.T_w_init, scene.T_w_end, scene.obstacles + blocked)
    return plan_object_path_ompl(problem, scene.lift_m, ObjectPathOptions(
        clearance_m=options.object_clearance_m, step_m=options.waypoint_step_m, time_budget_s=options.stage2_budget_s,
        seed=scene.seed % (2**31)))


def _plan_stage1(
    ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], order: tuple[int, ...]
) -> tuple[TrajectoryBuilder, list[GraspConfiguration]]:
    """Approach of every robot in ``order``: base route, arm to the pre-grasp, straight reach."""
    builder = TrajectoryBuilder(q_start=ctx.q_home.copy(), grip_start=np.zeros(len(configs)))
    footprint = object_footprint(scene.object.parts, scene.T_w_init)
    aligned = list(configs)
    for index in order:
        c = configs[index]
        others = np.array([ctx.pivot_world(j, builder.q_last[j][:3]) for j in range(len(configs)) if j != c.robot])
        q_start = builder.q_last[c.robot][:3]
        c = _align_yaw(c, q_start[2])
        route = plan_base_route(ctx, c.robot, q_start, c.q_pregrasp[:3], others, footprint)
        aligned[index] = c
        waypoints = np.repeat(builder.q_last[None], len(route), axis=0)
        waypoints[:, c.robot, :3] = route
        builder.add_path(f"base_{c.robot}", waypoints)
        arm_path = _checked_joint_path(ctx, scene, builder.q_last, c.robot, c.q_pregrasp)
        builder.add_path(f"arm_{c.robot}", arm_path)
        approach = cartesian_approach(ctx, c)
        waypoints = np.repeat(builder.q_last[None], len(approach), axis=0)
        waypoints[:, c.robot] = approach
        builder.add_path(f"reach_{c.robot}", waypoints)
    return builder, aligned


def _align_yaw(config: GraspConfiguration, start_yaw: float) -> GraspConfiguration:
    """Shift the config's base yaw by whole turns so the base turns the short way from ``start_yaw``."""
    turns = np.round((start_yaw - config.q_pregrasp[2]) / (2 * np.pi))
    shift = np.zeros(len(config.q_grasp))
    shift[2] = 2 * np.pi * turns
    return GraspConfiguration(config.robot, config.label, config.q_grasp + shift, config.q_pregrasp + shift,
                              config.T_w_site, config.T_o_site, config.limit_margin)


def _checked_joint_path(
    ctx: PlanningContext, scene: Scene, q_all: np.ndarray, robot: int, q_goal: np.ndarray
) -> np.ndarray:
    """Straight joint-space move of one robot, collision-checked at evenly spaced samples."""
    waypoints = np.repeat(q_all[None], ARM_CHECK_SAMPLES, axis=0)
    for k, s in enumerate(np.linspace(0.0, 1.0, ARM_CHECK_SAMPLES + 1)[1:]):
        waypoints[k, robot] = (1 - s) * q_all[robot] + s * q_goal
        hits = ctx.collisions(waypoints[k], scene.T_w_init, grasping=False)
        if hits:
            raise StageFailure("planning_stage1", f"robot {robot}: arm move to the pre-grasp collides ({hits[0]})")
    return waypoints


def _object_duration(poses: np.ndarray, options: PlanningOptions) -> float:
    """Shortest phase duration [s] that keeps the object within its speed limits."""
    p = poses[:, :3, 3]
    horizontal = float(np.sum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)))
    vertical = float(np.sum(np.abs(np.diff(p[:, 2]))))
    yaw = np.unwrap(np.arctan2(poses[:, 1, 0], poses[:, 0, 0]))
    turn = float(np.abs(yaw[-1] - yaw[0]))
    average = max(horizontal / options.object_speed_mps, vertical / options.lift_speed_mps,
                  np.rad2deg(turn) / options.object_yaw_rate_dps)
    return MIN_JERK_PEAK * average


def _retreat(
    ctx: PlanningContext, configs: list[GraspConfiguration], q: np.ndarray, T_w_o: np.ndarray, offset: float
) -> np.ndarray:
    """(1, N, n) joints with every gripper backed off ``offset`` [m] along its approach axis."""
    q_out = q.copy()
    for c in configs:
        T = T_w_o @ c.T_o_site
        T[:3, 3] -= offset * T[:3, 2]  # the grip site's z axis is the approach direction
        result = solve_ik(ctx.robots[c.robot], ctx.data, T, q[c.robot], q_posture=q[c.robot],
                          posture_weights=ctx.robots[c.robot].weights(5.0, 1.0))
        q_out[c.robot] = result.q
    return q_out[None]
