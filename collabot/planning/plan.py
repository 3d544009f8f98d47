"""The whole motion plan of an episode: stage 1 (approach), grasp, stage 2 (carry), release."""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from collabot.errors import StageFailure
from collabot.geometry import angle_between_rotations, invert_transform, rotation_about_z
from collabot.planning.approach import cartesian_approach, plan_base_route
from collabot.planning.base_route import CLEARANCE, FOOTPRINT_RADIUS
from collabot.planning.carry import (
    ObjectPath,
    closed_chain_error,
    follow_object_path,
    plan_object_path,
    plan_turnover_path,
)
from collabot.planning.context import PlanningContext
from collabot.planning.culprits import robots_named
from collabot.planning.floor_obstacles import CARRIED_BASE_RADIUS_M, OTHER_ROBOT_RADIUS, scene_floor_obstacles
from collabot.planning.footprint import convex_hull, outline
from collabot.planning.grasp_ik import GraspConfiguration
from collabot.planning.ik import solve_ik
from collabot.planning.neo import timed_object_poses, track_object_path
from collabot.planning.object_path import (
    CarryEnds,
    CarryProblem,
    ObjectPathOptions,
    carry_ends,
    move_length,
    plan_object_path_ompl,
)
from collabot.planning.options import PlanningOptions
from collabot.planning.stage1 import Stage1Options, plan_arm_path_ompl, plan_base_path_ompl
from collabot.planning.timing import JointLimits, builder_phase, ruckig_segment, time_shared_path
from collabot.robots.trajectory import MIN_JERK_PEAK, SAMPLE_RATE_HZ, JointTrajectory, TrajectoryBuilder
from collabot.scene import Scene, StaticBox

ARM_HALF_WIDTH_M = 0.1  # half the width of the floor strip an arm spans from its base to the grasp
STILL_RAD = 1e-4  # [rad or m] a carry segment whose joints move less than this is held, not timed
RETREAT_STEPS = 5  # waypoints of the straight back-off after release
NEO_STEP_S = 0.05  # [s] the closed-chain QP's control step
NEO_SPEED_MPS, NEO_YAW_RATE_DPS = 0.1, 10.0  # reference speed of the object while the QP follows it


@dataclass(frozen=True)
class Plan:
    """Timed joint trajectory for all robots plus what the planner measured.

    Attributes:
        trajectory: every phase from the initial configuration to the retreat after release.
        closed_chain_position_error: largest planned gripper-to-gripper drift [m] while carrying.
        closed_chain_rotation_error: the same for orientation [rad].
        stage1_s / stage2_s: planning wall time [s] of the approach and of the carry.
        object_path_length_m: the planned carry's length (metres plus 0.5 m per radian turned).
        object_poses: (K, 4, 4) the planned object path, lift to lower (for the episode sheet).
    """

    trajectory: JointTrajectory
    closed_chain_position_error: float
    closed_chain_rotation_error: float
    stage1_s: float
    stage2_s: float
    object_path_length_m: float = float("nan")
    object_poses: np.ndarray | None = None


def plan_motion(
    ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], options: PlanningOptions,
    grip_close_s: float, settle_s: float,
) -> Plan:
    """Plan approach, grasp, carry and release for every robot.

    Raises:
        StageFailure: ``planning_stage1`` / ``planning_stage2`` with the reason.
    """
    configs = sorted(configs, key=lambda c: c.robot)
    try:
        return _plan_motion(ctx, scene, configs, options, grip_close_s, settle_s)
    except StageFailure as failure:  # name the grasps it depends on, for the planner's fallback
        raise failure.blaming({c.robot: c.label for c in configs}) from None


def _plan_motion(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], options: PlanningOptions,
                 grip_close_s: float, settle_s: float) -> Plan:
    """``plan_motion`` for ``configs`` sorted by robot."""
    started = time.perf_counter()
    ends = None
    if is_level_carry(scene) and options.object_path == "ompl":
        # the formation must be able to stand at the carry's ends: checked before stage 1 is planned
        ends = carry_ends(_carry_problem(ctx, scene, configs, ()), _path_options(options, scene))
    start = TrajectoryBuilder(q_start=ctx.q_home.copy(), grip_start=np.zeros(len(configs)))
    try:
        builder, aligned = _plan_stage1_orders(ctx, scene, configs, options, start)
    except StageFailure:
        # no order works: robots waiting at home on one another's goals (six round a table
        # swapping sides) first drive out of the way, then the orders are tried again
        cleared = make_way(ctx, scene, configs)
        if cleared is None:
            raise
        builder, aligned = _plan_stage1_orders(ctx, scene, configs, options, cleared)
    stage1 = time.perf_counter() - started

    started = time.perf_counter()
    # the trackers' integrators settle every gripper on its grasp before the fingers close: a
    # few millimetres of offset across a 3 cm slab leave one finger without contact
    builder.add_hold("align", 1.0)
    builder.add_hold("close", grip_close_s, grip=np.ones(len(configs)))
    builder.add_hold("settle", 0.5)
    q = builder.q_last.copy()
    path, carried = _plan_carry(ctx, scene, aligned, q, options, ends)
    limits = [JointLimits.for_robot(kin, options.carry_acceleration_scale) for kin in ctx.robots]
    for name, poses, segment in zip(("lift", "move", "lower"), (path.lift, path.move, path.lower), carried,
                                    strict=True):
        minimum = _object_duration(poses, options)
        if np.max(np.abs(segment - q)) < STILL_RAD:  # nothing to move (a lift in place has no move)
            builder.add_hold(name, max(minimum, 1.0 / SAMPLE_RATE_HZ))
            continue
        if options.timing == "toppra":
            timed = time_shared_path(np.concatenate([q[None], segment]), limits, min_duration=minimum)
            builder.add_timed(name, *builder_phase(timed))
        else:
            builder.add_path(name, segment, min_duration=minimum)
        q = segment[-1].copy()
    position_error, rotation_error = closed_chain_error(ctx, np.concatenate(carried, axis=0))
    builder.add_hold("release", grip_close_s, grip=np.zeros(len(configs)))
    _add_move(builder, "retreat", _retreat(ctx, aligned, q, scene.T_w_end, options.pregrasp_offset_m),
              [JointLimits.for_robot(kin) for kin in ctx.robots])
    builder.add_hold("final", settle_s)
    stage2 = time.perf_counter() - started
    return Plan(builder.build(), position_error, rotation_error, stage1, stage2, move_length(path.move),
                np.concatenate([path.lift, path.move, path.lower]))


def plan_set_down(ctx: PlanningContext, configs: Sequence[GraspConfiguration], q: np.ndarray, rest_z: float,
                  options: PlanningOptions, grip_close_s: float, settle_s: float) -> JointTrajectory:
    """The motion that puts a held object straight down where the (N, n) joints ``q`` hold it,
    lets go and backs every gripper off (slip recovery): the object's pose is where the grip sites
    say (robot 0's, through its grasp), lowered until its frame is at ``rest_z`` (its resting
    height on the floor), the arms following it as in stage 2.

    The trajectory's phases are named as a carry's (settle, lift and move hold still) so the
    rollout eases the payload's feed-forward out over the release as it does after a carry.

    Raises:
        StageFailure: ``planning_stage2`` when a robot cannot follow the object down.
    """
    robot0 = next(c for c in configs if c.robot == 0)
    kin = ctx.robots[0]
    kin.set(ctx.data, q[0])
    T_w_o = kin.site_pose(ctx.data) @ invert_transform(robot0.T_o_site)
    drop = max(float(T_w_o[2, 3] - rest_z), 0.0)
    steps = max(int(np.ceil(drop / 0.01)), 1)
    poses = np.repeat(T_w_o[None], steps, axis=0)
    poses[:, 2, 3] -= drop * np.arange(1, steps + 1) / steps
    # the arms keep the posture they hold the object in now (the plan's grasp posture may differ
    # by a whole turn of a base's yaw)
    holding = [GraspConfiguration(c.robot, c.label, q[c.robot].copy(), q[c.robot].copy(), c.T_w_site, c.T_o_site,
                                  c.limit_margin) for c in configs]
    lowered = follow_object_path(ctx, holding, q, poses)
    builder = TrajectoryBuilder(q_start=q.copy(), grip_start=np.ones(len(configs)))
    for name in ("settle", "lift", "move"):
        builder.add_hold(name, 2.0 / SAMPLE_RATE_HZ)
    builder.add_path("lower", lowered, min_duration=_object_duration(np.concatenate([T_w_o[None], poses]), options))
    builder.add_hold("release", grip_close_s, grip=np.zeros(len(configs)))
    builder.add_path("retreat", _retreat(ctx, holding, lowered[-1], poses[-1], options.pregrasp_offset_m))
    builder.add_hold("final", settle_s)
    return builder.build()


def _plan_carry(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], q: np.ndarray,
                options: PlanningOptions, ends: CarryEnds | None = None) -> tuple[ObjectPath, list[np.ndarray]]:
    """The object path and the (K, N, n) joint paths that follow it, segment by segment (``ends``:
    the carry's ends as checked before stage 1, reused by the first search).

    Where a robot cannot follow the object (IK fails or it collides), that pose is marked
    collision-prone: a box is placed there and the object path replanned, at most
    ``stage2_replans`` times, before the stage fails.
    """
    blocked: list[StaticBox] = []
    for attempt in range(options.stage2_replans + 1):
        path = _object_path(ctx, scene, configs, options, tuple(blocked), None if blocked else ends)
        q_segment, carried, T_prev = q.copy(), [], scene.T_w_init
        try:
            for poses in (path.lift, path.move, path.lower):
                carried.append(_follow(ctx, configs, q_segment, T_prev, poses, options.follower))
                q_segment, T_prev = carried[-1][-1].copy(), poses[-1]
        except StageFailure as failure:
            if failure.pose is None or options.object_path != "ompl" or attempt == options.stage2_replans:
                raise
            blocked.append(StaticBox(f"collision_prone{attempt}", np.r_[failure.pose[:2, 3], 0.5],
                                     np.array([0.1, 0.1, 0.5])))
            continue
        return path, carried
    raise AssertionError("unreachable: the last attempt returns or raises")


def _follow(ctx: PlanningContext, configs: list[GraspConfiguration], q: np.ndarray, T_prev: np.ndarray,
            poses: np.ndarray, follower: str) -> np.ndarray:
    """(K, N, n) joints holding every grip site on the object along (K, 4, 4) ``poses``.

    Raises:
        StageFailure: ``planning_stage2`` with the object pose where a robot could not follow.
    """
    if follower == "ik":
        return follow_object_path(ctx, configs, q, poses)
    # one reference per control step at a speed the joints can follow; the result is read back
    # at the waypoints, which the timing stage then times
    references = timed_object_poses(np.concatenate([T_prev[None], poses]), NEO_STEP_S, NEO_SPEED_MPS,
                                    np.deg2rad(NEO_YAW_RATE_DPS))
    path, info = track_object_path(ctx, configs, q, references, NEO_STEP_S)
    if info.blocked:
        k = info.blocked[0]
        raise StageFailure("planning_stage2", f"a robot cannot follow the object at reference {k} (QP slack)",
                           pose=references[k])
    rows = np.round(np.linspace(0, len(references) - 1, len(poses) + 1)[1:]).astype(int)
    for k, row in enumerate(rows):
        hits = ctx.collisions(path[row], references[row], grasping=True)
        if hits:
            raise StageFailure("planning_stage2", f"collision at object waypoint {k}: {hits[0]}",
                               pose=references[row], robots=robots_named(hits[0]))
    return path[rows]


def _object_path(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], options: PlanningOptions,
                 blocked: tuple[StaticBox, ...], ends: CarryEnds | None = None) -> ObjectPath:
    """OMPL's level carry around the scene's boxes (and the poses marked collision-prone), or the
    straight line. A start or goal that is not level (tipped onto a block, laid on its back) turns
    over on the direct path about the grasps' centroid (righting or flipping it in place needs no detour)."""
    if not is_level_carry(scene):
        pivot_o = np.mean([c.T_o_site[:3, 3] for c in configs], axis=0)
        return plan_turnover_path(scene.object.mesh().vertices, scene.T_w_init, scene.T_w_end, scene.lift_m,
                                  options.waypoint_step_m, pivot_o)
    if options.object_path == "straight":
        return plan_object_path(scene.T_w_init, scene.T_w_end, scene.lift_m, options.waypoint_step_m)
    return plan_object_path_ompl(_carry_problem(ctx, scene, configs, blocked), scene.lift_m,
                                 _path_options(options, scene), ends)


def is_level_carry(scene: Scene) -> bool:
    """Whether the object starts and ends upright (a level carry)."""
    return all(abs(T[2, 2] - 1.0) < 1e-6 for T in (scene.T_w_init, scene.T_w_end))


def _path_options(options: PlanningOptions, scene: Scene) -> ObjectPathOptions:
    return ObjectPathOptions(clearance_m=options.object_clearance_m, step_m=options.waypoint_step_m,
                             time_budget_s=options.stage2_budget_s, iterations=options.stage2_iterations,
                             seed=scene.seed % (2**31))


def _carry_problem(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration],
                   blocked: tuple[StaticBox, ...]) -> CarryProblem:
    """Stage 2's problem for the formation ``configs`` hold, round the scene's boxes and ``blocked``."""
    pieces, owners = _carried_outline(ctx, scene, configs)
    return CarryProblem(scene.object, scene.T_w_init, scene.T_w_end, scene.obstacles + blocked,
                        carried_outline=pieces, piece_robots=owners)


def _carried_outline(ctx: PlanningContext, scene: Scene,
                     configs: list[GraspConfiguration]) -> tuple[list[np.ndarray], list[int | None]]:
    """Object-frame convex floor pieces of the carried formation: the object's outline, every
    robot's base disc at its grasp configuration, and the strip its arm spans from there to the
    grasp; and the robot each belongs to (None: the object).

    The robots keep their places around the object while carrying (the closed chain), so this is
    the formation's floor outline; the object-path planner only adds its clearance to it. The
    pieces stay separate: the floor between two robots is free (a table may stand there).
    """
    T_o_w = invert_transform(scene.T_w_init)
    angles = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    disc = CARRIED_BASE_RADIUS_M * np.column_stack([np.cos(angles), np.sin(angles)])
    pieces = [outline(scene.object.parts)]
    owners: list[int | None] = [None]
    for c in configs:
        owners += [c.robot, c.robot]
        pivot_w = ctx.pivot_world(c.robot, c.q_grasp[:3])
        pivot_o = (T_o_w[:3, :3] @ np.r_[pivot_w, 0.0] + T_o_w[:3, 3])[:2]
        grasp_o = c.T_o_site[:2, 3]
        pieces.append(pivot_o + disc)
        along = grasp_o - pivot_o
        side = ARM_HALF_WIDTH_M * np.array([-along[1], along[0]]) / max(np.linalg.norm(along), 1e-9)
        pieces.append(convex_hull(np.array([pivot_o + side, pivot_o - side, grasp_o - side, grasp_o + side])))
    return pieces, owners


def _plan_stage1_orders(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration],
                        options: PlanningOptions, start: TrajectoryBuilder,
                        ) -> tuple[TrajectoryBuilder, list[GraspConfiguration]]:
    """Stage 1 from ``start`` in the first of ``stage1_orders`` that can be planned; else the
    first order's failure."""
    failures: list[StageFailure] = []
    for order in stage1_orders(ctx, configs, start.q_last):
        try:
            return _plan_stage1(ctx, scene, configs, order, options, start.copy())
        except StageFailure as failure:
            if failure.category != "planning_stage1":
                raise
            failures.append(failure)
    raise failures[0]


def stage1_orders(ctx: PlanningContext, configs: list[GraspConfiguration],
                  q_start: np.ndarray) -> Iterator[tuple[int, ...]]:
    """The orders stage 1 tries its robots in from (N, n) ``q_start``: the paper's
    sequential one, then every other in which no robot drives to a goal that a robot still
    waiting where it started blocks.

    Such an order fails at once whatever else happens (the goal lacks the clearance every base
    route needs), so leaving it out changes no outcome; with six robots round a table, trying
    the 719 other orders one by one took minutes to refuse a formation.
    """
    waiting = blocking_starts(ctx, configs, q_start)
    before = {index: {j for j, blocked in waiting.items() if index in blocked} for index in range(len(configs))}
    first = tuple(range(len(configs)))
    yield first
    for order in itertools.permutations(first):
        moved: set[int] = set()
        for index in order:
            if not before[index] <= moved:
                break
            moved.add(configs[index].robot)
        else:
            if order != first:
                yield order


def blocking_starts(ctx: PlanningContext, configs: list[GraspConfiguration],
                    q_start: np.ndarray) -> dict[int, set[int]]:
    """{robot j: the indices of ``configs`` whose goal j blocks while it waits at ``q_start``}:
    the goal pivot lacks a base route's clearance from j's disc."""
    starts = {j: ctx.pivot_world(j, q_start[j][:3]) for j in range(len(ctx.robots))}
    return {j: {index for index, c in enumerate(configs)
                if c.robot != j and _blocks(xy, ctx.pivot_world(c.robot, c.q_pregrasp[:3]))}
            for j, xy in starts.items()}


def _blocks(pivot: np.ndarray, goal: np.ndarray) -> bool:
    """Whether a base waiting with its pivot at ``pivot`` leaves the goal pivot ``goal`` less
    clearance than every base route needs (``FOOTPRINT_RADIUS + CLEARANCE``; exactly that is clear)."""
    return float(np.linalg.norm(goal - pivot)) - OTHER_ROBOT_RADIUS < FOOTPRINT_RADIUS + CLEARANCE - 1e-6


# where a robot waiting on another's goal may drive to: this far from home [m], turned off the
# line away from the object by these angles [deg], the nearest first
HOLDING_DISTANCES_M = np.arange(0.3, 2.01, 0.1)
HOLDING_TURNS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0)


def make_way(ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration]) -> TrajectoryBuilder | None:
    """A trajectory in which every robot waiting at home on another robot's goal drives, one by
    one, to a holding spot clear of every goal, of the room's walls, the object and the boxes, and
    of the other robots; None when no robot blocks a goal, or one finds no holding spot.

    A holding spot lies out from the robot's home, away from the object (``HOLDING_*``); the move
    is an A* floor route.
    """
    waiting = [j for j, blocked in blocking_starts(ctx, configs, ctx.q_home).items() if blocked]
    if not waiting:
        return None
    builder = TrajectoryBuilder(q_start=ctx.q_home.copy(), grip_start=np.zeros(len(configs)))
    centre = scene.T_w_init[:2, 3]
    for j in waiting:
        q = builder.q_last
        others = {k: ctx.pivot_world(k, q[k][:3]) for k in range(len(ctx.robots)) if k != j}
        floor = scene_floor_obstacles(scene, others)
        goals = [ctx.pivot_world(c.robot, c.q_pregrasp[:3]) for c in configs if c.robot != j]
        home = ctx.pivot_world(j, q[j][:3])
        away = (home - centre) / max(float(np.linalg.norm(home - centre)), 1e-9)
        spot = next((xy for distance in HOLDING_DISTANCES_M for turn in np.deg2rad(HOLDING_TURNS_DEG)
                     for xy in [home + distance * (rotation_about_z(turn)[:2, :2] @ away)]
                     if floor.nearest(xy)[0] >= FOOTPRINT_RADIUS + CLEARANCE
                     and not any(_blocks(xy, goal) for goal in goals)), None)
        if spot is None:
            return None
        yaw = ctx.base_mounts[j][2] + q[j][2]
        try:
            route = plan_base_route(ctx, j, q[j][:3], ctx.base_joints_at_pivot(j, spot, yaw), floor)
        except StageFailure:
            return None
        waypoints = np.repeat(q[None], len(route), axis=0)
        waypoints[:, j, :3] = route
        builder.add_path(f"make_way_{j}", waypoints)
    return builder


def _plan_stage1(
    ctx: PlanningContext, scene: Scene, configs: list[GraspConfiguration], order: tuple[int, ...],
    options: PlanningOptions, builder: TrajectoryBuilder,
) -> tuple[TrajectoryBuilder, list[GraspConfiguration]]:
    """Approach of every robot in ``order``, appended to ``builder``: base route (A* or OMPL
    RRT*), the arm to the pre-grasp (straight in joint space when free, else OMPL RRTConnect),
    straight reach."""
    stage1 = Stage1Options(time_budget_s=options.stage1_budget_s, seed=scene.seed % (2**31))
    limits = [JointLimits.for_robot(kin) for kin in ctx.robots]
    aligned = list(configs)
    for index in order:
        c = configs[index]
        # the bases drive round the object, the scene's fixed boxes and the parked robots alike
        floor = scene_floor_obstacles(scene, {j: ctx.pivot_world(j, builder.q_last[j][:3])
                                              for j in range(len(configs)) if j != c.robot})
        q_start = builder.q_last[c.robot][:3]
        c = _align_yaw(c, q_start[2])
        if options.stage1_base == "ompl":
            route = plan_base_path_ompl(ctx, c.robot, q_start, c.q_pregrasp[:3], floor, stage1)
        else:
            route = plan_base_route(ctx, c.robot, q_start, c.q_pregrasp[:3], floor)
        aligned[index] = c
        waypoints = np.repeat(builder.q_last[None], len(route), axis=0)
        waypoints[:, c.robot, :3] = route
        builder.add_path(f"base_{c.robot}", waypoints)
        arm_path = plan_arm_path_ompl(ctx, builder.q_last, c.robot, c.q_pregrasp, scene.T_w_init, stage1)
        _add_move(builder, f"arm_{c.robot}", arm_path, limits)
        approach = cartesian_approach(ctx, c)
        waypoints = np.repeat(builder.q_last[None], len(approach), axis=0)
        waypoints[:, c.robot] = approach
        builder.add_path(f"reach_{c.robot}", waypoints)
    return builder, aligned


def _add_move(builder: TrajectoryBuilder, name: str, waypoints: np.ndarray, limits: list[JointLimits]) -> None:
    """Append a move from rest to rest: a straight joint-space move as a Ruckig jerk-limited,
    phase-synchronised segment (it stays on the checked line); a path through several distinct
    waypoints as the min-jerk phase."""
    path = np.concatenate([builder.q_last[None], waypoints]).reshape(len(waypoints) + 1, -1)
    direction = path[-1] - path[0]
    length = float(np.linalg.norm(direction))
    offsets = path - path[0]
    along = offsets @ direction / max(length**2, 1e-12)
    if length > 1e-9 and np.max(np.abs(offsets - along[:, None] * direction)) < 1e-9:
        zero = np.zeros_like(builder.q_last)
        segment = ruckig_segment(builder.q_last, zero, zero, waypoints[-1], JointLimits.stack(limits),
                                 1.0 / SAMPLE_RATE_HZ, straight=True)
        builder.add_timed(name, *builder_phase(segment))
    else:
        builder.add_path(name, waypoints)


def _align_yaw(config: GraspConfiguration, start_yaw: float) -> GraspConfiguration:
    """Shift the config's base yaw by whole turns so the base turns the short way from ``start_yaw``."""
    turns = np.round((start_yaw - config.q_pregrasp[2]) / (2 * np.pi))
    shift = np.zeros(len(config.q_grasp))
    shift[2] = 2 * np.pi * turns
    return GraspConfiguration(config.robot, config.label, config.q_grasp + shift, config.q_pregrasp + shift,
                              config.T_w_site, config.T_o_site, config.limit_margin)


def _object_duration(poses: np.ndarray, options: PlanningOptions) -> float:
    """Shortest phase duration [s] that keeps the object within its speed limits."""
    p = poses[:, :3, 3]
    horizontal = float(np.sum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)))
    vertical = float(np.sum(np.abs(np.diff(p[:, 2]))))
    yaw = np.unwrap(np.arctan2(poses[:, 1, 0], poses[:, 0, 0]))
    # a level path turns by its yaw; one that turns over (righting, flipping) by its geodesic angle
    turn = max(float(np.abs(yaw[-1] - yaw[0])), angle_between_rotations(poses[0][:3, :3], poses[-1][:3, :3]))
    average = max(horizontal / options.object_speed_mps, vertical / options.lift_speed_mps,
                  np.rad2deg(turn) / options.object_yaw_rate_dps)
    return MIN_JERK_PEAK * average


def _retreat(
    ctx: PlanningContext, configs: list[GraspConfiguration], q: np.ndarray, T_w_o: np.ndarray, offset: float,
    steps: int = RETREAT_STEPS,
) -> np.ndarray:
    """(steps, N, n) joints backing every gripper off ``offset`` [m] along its approach axis in a
    straight line, each waypoint solved from the last.

    One joint-space move to the backed-off solution is not a straight line for the fingers: on
    Tbl it swept an open finger up through the top's edge and tipped the table over after it was
    put down. A robot whose IK does not converge at a waypoint holds its last one.
    """
    path = np.repeat(q[None], steps, axis=0)
    for c in configs:
        q_i = q[c.robot].copy()
        for k in range(steps):
            T = T_w_o @ c.T_o_site
            T[:3, 3] -= offset * (k + 1) / steps * T[:3, 2]  # the grip site's z axis is the approach direction
            result = solve_ik(ctx.robots[c.robot], ctx.data, T, q_i, q_posture=q_i,
                              posture_weights=ctx.robots[c.robot].weights(5.0, 1.0))
            if result.converged:
                q_i = result.q
            path[k, c.robot] = q_i
    return path
