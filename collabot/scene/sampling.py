"""A seeded episode scene: the object instance, p_init, p_end and the robots' initial poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collabot.errors import StageFailure
from collabot.geometry import make_transform, rotation_about_z
from collabot.objects import ObjectModel, sample_family, sample_table
from collabot.objects.families import with_mass
from collabot.objects.options import LibraryObject
from collabot.robots.assembly import BASE_FOOTPRINT_RADIUS_M
from collabot.scene.options import FIXTURE_TOP_THICKNESS_M, PathObstacle, StartPose, TableFixture, TaskConfig
from collabot.scene.room_checks import ROOM_HALF_M

TIPPING_MARGIN_DEG = 2.0
OBSTACLE_CLEARANCE_M = 0.3  # PROTOCOL.md: no base closer than this to an obstacle
BASE_RADIUS_M = 0.45  # a mobile base's footprint radius, so the clearance is from its edge
WALL_CLEARANCE_M = 0.05  # [m] beyond a base's footprint disc at the goal, as stage 1 keeps from walls
GOAL_DRAWS = 64


@dataclass(frozen=True)
class StaticBox:
    """A fixed box in the room (a support block, an obstacle): centre and half sizes [m], world frame."""

    name: str
    center: np.ndarray
    half_size: np.ndarray


@dataclass(frozen=True)
class Scene:
    """Everything random about one episode, fixed by its seed.

    Attributes:
        task: task name.
        seed: the episode seed.
        object: the object instance.
        T_w_init: (4, 4) initial object pose.
        T_w_end: (4, 4) goal object pose.
        base_poses: (N, 3) initial base poses as (x [m], y [m], yaw [rad]) in the world.
        instruction: the task's language instruction.
        lift_m: how high the object is carried [m].
        obstacles: fixed boxes of the scene (the Tilted TABLE's support block).
    """

    task: str
    seed: int
    object: ObjectModel
    T_w_init: np.ndarray
    T_w_end: np.ndarray
    base_poses: np.ndarray
    instruction: str
    lift_m: float
    obstacles: tuple[StaticBox, ...] = ()

    @property
    def num_robots(self) -> int:
        return len(self.base_poses)


def episode_seed(experiment_seed: int, task_index: int, episode_index: int) -> int:
    """Per-episode seed from the experiment seed, so episode k is the same alone or in a batch."""
    sequence = np.random.SeedSequence(experiment_seed, spawn_key=(task_index, episode_index))
    return int(sequence.generate_state(1)[0])


def instance_seed(experiment_seed: int, task_index: int, instance: int) -> int:
    """Seed of a task's object instance ``instance``; its spawn key has three entries, so it never
    equals an episode seed (two entries)."""
    sequence = np.random.SeedSequence(experiment_seed, spawn_key=(task_index, instance, 0))
    return int(sequence.generate_state(1)[0])


def experiment_seeds(experiment_seed: int, task_index: int, episode_index: int,
                     instances: int | None) -> tuple[int, int | None]:
    """(episode seed, object seed) of episode ``episode_index`` of a task: with ``instances`` the
    episodes share that many object instances (episode k uses instance k mod instances)."""
    seed = episode_seed(experiment_seed, task_index, episode_index)
    return seed, instance_seed(experiment_seed, task_index, episode_index % instances) if instances else None


def sample_scene(task: TaskConfig, seed: int, object_seed: int | None = None) -> Scene:
    """Draw the object, the goal pose and the robots' initial base poses from ``seed``.

    Args:
        object_seed: draw the object instance from this seed instead (episodes sharing an
            instance, PROTOCOL.md); the rest of the scene still comes from ``seed``.
    """
    rng = np.random.default_rng(seed)
    object_rng = rng if object_seed is None else np.random.default_rng(object_seed)
    if isinstance(task.object, LibraryObject):
        obj = sample_family(task.object.family, object_rng, task.object.ranges)
        if task.object.mass_kg is not None:
            obj = with_mass(obj, task.object.family, task.object.mass_kg.draw(object_rng))
    else:
        obj = sample_table(task.object, object_rng)
    origin = np.array([*task.start.position_m, 0.0])
    lift, offset, T_w_end = _draw_goal(task, obj, origin, rng)
    path_boxes = tuple(_path_obstacle(k, entry, origin, offset) for k, entry in enumerate(task.obstacles))
    if task.fixture is not None:
        path_boxes += fixture_boxes(task.fixture, obj, T_w_end, rng)
    bases = _sample_base_poses(task, rng, origin[:2], path_boxes)
    # drawn last, so tasks without a tilt keep the object, goal and bases they always had
    T_w_init, support = make_transform(np.eye(3), origin), ()
    if task.start.tilt_deg.high > 0:
        tilt = np.deg2rad(rng.uniform(task.start.tilt_deg.low, task.start.tilt_deg.high))
        T_tilt, blocks = tilted_start(obj, tilt, task.start)
        T_w_init = make_transform(T_tilt[:3, :3], T_tilt[:3, 3] + origin)
        support = tuple(StaticBox(b.name, b.center + origin, b.half_size) for b in blocks)
    return Scene(task.name, seed, obj, T_w_init, T_w_end, bases, task.instruction, lift, support + path_boxes)


def _draw_goal(task: TaskConfig, obj: ObjectModel, origin: np.ndarray,
               rng: np.random.Generator) -> tuple[float, np.ndarray, np.ndarray]:
    """(lift, goal offset from p_init, T_w_end): the motion's ranges drawn until the team fits the room
    at the goal, the first draw that fits kept.

    The load-time room check bounds the object alone over every draw; the robots set it down
    standing round it, a base's pivot ``base_standoff_m`` off its grip point on the outline and its
    footprint beyond that, so a goal drawn near a wall is a goal no team can reach. Fixed ranges
    draw nothing, so tasks whose first draw fits keep the scenes they always had.
    """
    motion = task.motion
    reach = task.robot.base_standoff_m + BASE_FOOTPRINT_RADIUS_M + WALL_CLEARANCE_M
    vertices = obj.mesh().vertices
    for _ in range(GOAL_DRAWS):
        lift, distance, turn = motion.lift_m.draw(rng), motion.translate_m.draw(rng), motion.yaw_deg.draw(rng)
        direction = np.deg2rad(rng.uniform(motion.direction_deg.low, motion.direction_deg.high))
        offset = distance * np.array([np.cos(direction), np.sin(direction), 0.0])
        T_w_end = make_transform(rotation_about_z(np.deg2rad(turn)), origin + offset)
        if motion.flip_deg:
            T_w_end = flipped_goal(obj, T_w_end, np.deg2rad(motion.flip_deg))
        footprint = vertices[:, :2] @ T_w_end[:2, :2].T + T_w_end[:2, 3]
        if np.max(np.abs(footprint)) + reach <= ROOM_HALF_M:
            return lift, offset, T_w_end
    raise StageFailure("planning_stage2", f"no goal of {GOAL_DRAWS} drawn from motion.translate_m and "
                                          "motion.direction_deg leaves the robots room between the object "
                                          f"and the walls ({reach:.2f} m beyond its outline)")


def flipped_goal(obj: ObjectModel, T_w_goal: np.ndarray, flip: float) -> np.ndarray:
    """``T_w_goal`` turned by ``flip`` [rad] about the object's x axis (+90°: a chair, back on −y,
    laid on its back), resting on the floor with its floor outline centred where it was."""
    c, s = np.cos(flip), np.sin(flip)
    R = T_w_goal[:3, :3] @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    vertices = obj.mesh().vertices
    before = vertices @ T_w_goal[:3, :3].T
    after = vertices @ R.T
    centre = 0.5 * (before.min(axis=0) + before.max(axis=0)) - 0.5 * (after.min(axis=0) + after.max(axis=0))
    position = T_w_goal[:3, 3] + np.array([centre[0], centre[1], -after[:, 2].min()])
    return make_transform(R, position)


def fixture_boxes(fixture: TableFixture, obj: ObjectModel, T_w_goal: np.ndarray,
                  rng: np.random.Generator) -> tuple[StaticBox, ...]:
    """The static table of an Align task as boxes (top and four legs): its long side faces the
    object's front (+y) at the goal, ``fixture.clearance_m`` from the object's front edge."""
    length, width = fixture.top_length_m.draw(rng), fixture.top_width_m.draw(rng)
    height, clearance = fixture.height_m.draw(rng), fixture.clearance_m.draw(rng)
    front = float(obj.mesh().vertices[:, 1].max())
    forward = T_w_goal[:3, 1]
    side = T_w_goal[:3, 0]
    centre = T_w_goal[:3, 3] + (front + clearance + width / 2) * forward
    # boxes are axis-aligned in the world: the table stands square to the room (TaskConfig
    # admits a fixture only with a yaw that is a multiple of 90°)
    half_x = abs(side[0]) * length / 2 + abs(forward[0]) * width / 2
    half_y = abs(side[1]) * length / 2 + abs(forward[1]) * width / 2
    thickness, leg = FIXTURE_TOP_THICKNESS_M, fixture.leg_width_m / 2
    top = StaticBox("fixture_top", np.r_[centre[:2], height - thickness / 2], np.array([half_x, half_y, thickness / 2]))
    boxes = [top]
    for k, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        xy = centre[:2] + np.array([sx * (half_x - leg), sy * (half_y - leg)])
        boxes.append(StaticBox(f"fixture_leg{k}", np.r_[xy, (height - thickness) / 2],
                               np.array([leg, leg, (height - thickness) / 2])))
    return tuple(boxes)


def _path_obstacle(index: int, entry: PathObstacle, origin: np.ndarray, offset: np.ndarray) -> StaticBox:
    """The box ``entry`` placed along the straight path from ``origin`` (p_init) to ``origin + offset``."""
    direction = offset / np.linalg.norm(offset) if np.linalg.norm(offset) > 0 else np.array([1.0, 0.0, 0.0])
    left = np.array([-direction[1], direction[0], 0.0])
    half = np.array(entry.half_size_m)
    center = origin + entry.along * offset + entry.lateral_m * left + np.array([0.0, 0.0, half[2]])
    return StaticBox(f"obstacle{index}", center, half)


def tilted_start(obj: ObjectModel, tilt: float, start: StartPose) -> tuple[np.ndarray, tuple[StaticBox, ...]]:
    """The pose of ``obj`` tipped by ``tilt`` [rad] over the foot line on its −y side, and the block under it.

    The object turns about the x-parallel line through its lowest −y points on the floor (two
    legs stay down); the block's top meets the lowest point of the object beyond that line, so
    the top's edge rests on it. A tilt too small for the centre of mass to pass over the foot line
    (a wide table at 20°) is raised to the tipping angle plus 2°, the least at which it rests there.
    """
    vertices = obj.mesh().vertices
    foot_y = float(vertices[vertices[:, 2] < 0.01, 1].min())
    # below this angle the centre of mass is still over the foot line's inner side and the object
    # would fall back onto all its legs: it only rests on the block once tipped past it
    tipping = float(np.arctan2(obj.center_of_mass[1] - foot_y, obj.center_of_mass[2]))
    tilt = max(tilt, tipping + np.deg2rad(TIPPING_MARGIN_DEG))
    c, s = np.cos(tilt), np.sin(tilt)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])  # about +x: the top leans towards −y
    pivot = np.array([0.0, foot_y, 0.0])
    T_w_init = make_transform(rotation, pivot - rotation @ pivot)
    moved = vertices @ rotation.T + T_w_init[:3, 3]
    beyond = moved[moved[:, 1] < foot_y - 0.02]
    if len(beyond) == 0:
        raise StageFailure("planning_stage1", "the tilted object has no part beyond its foot line to rest on")
    rest = beyond[np.argmin(beyond[:, 2])]
    half = np.array([start.support_block_m[0] / 2, start.support_block_m[1] / 2, rest[2] / 2])
    # the block is centred under the resting point in y, shifted outwards so it bears the edge
    center = np.array([float(np.mean(moved[:, 0])), rest[1] - half[1] + 0.03, rest[2] / 2])
    return T_w_init, (StaticBox("support_block", center, half),)


def _sample_base_poses(task: TaskConfig, rng: np.random.Generator, center: np.ndarray,
                       obstacles: tuple[StaticBox, ...] = ()) -> np.ndarray:
    """Uniform in the annulus around the object at ``center``, rejecting bases too close to one
    another or within ``OBSTACLE_CLEARANCE_M`` of an obstacle box or a wall (PROTOCOL.md, 'Robots')."""
    placement = task.placement
    poses: list[np.ndarray] = []
    for _ in range(1000):
        if len(poses) == task.num_robots:
            return np.array(poses)
        # uniform in area: radius from the square root of a uniform draw
        r2 = rng.uniform(placement.radius_m.low**2, placement.radius_m.high**2)
        angle = rng.uniform(-np.pi, np.pi)
        xy = center + np.sqrt(r2) * np.array([np.cos(angle), np.sin(angle)])
        yaw = rng.uniform(-np.pi, np.pi)
        clear = all(_box_distance(xy, box) >= OBSTACLE_CLEARANCE_M + BASE_RADIUS_M for box in obstacles) \
            and np.max(np.abs(xy)) <= ROOM_HALF_M - OBSTACLE_CLEARANCE_M - BASE_RADIUS_M
        if clear and all(np.linalg.norm(xy - p[:2]) >= placement.min_base_separation_m for p in poses):
            poses.append(np.array([xy[0], xy[1], yaw]))
    raise StageFailure("planning_stage1", f"could not place {task.num_robots} robots in the annulus")


def _box_distance(xy: np.ndarray, box: StaticBox) -> float:
    """Horizontal distance [m] from the point ``xy`` to the footprint of ``box`` (0 inside)."""
    outside = np.maximum(np.abs(xy - box.center[:2]) - box.half_size[:2], 0.0)
    return float(np.linalg.norm(outside))
