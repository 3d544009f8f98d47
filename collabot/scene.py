"""A seeded episode scene: the object instance, p_init, p_end and the robots' initial poses."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collabot.config import LibraryObject, StartPose, TaskConfig
from collabot.errors import StageFailure
from collabot.geometry import make_transform, rotation_about_z
from collabot.objects import ObjectModel, sample_family, sample_table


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


def sample_scene(task: TaskConfig, seed: int) -> Scene:
    """Draw the object, the goal pose and the robots' initial base poses from ``seed``."""
    rng = np.random.default_rng(seed)
    if isinstance(task.object, LibraryObject):
        obj = sample_family(task.object.family, rng, task.object.ranges)
    else:
        obj = sample_table(task.object, rng)
    direction = np.deg2rad(rng.uniform(task.motion.direction_deg.low, task.motion.direction_deg.high))
    offset = task.motion.translate_m * np.array([np.cos(direction), np.sin(direction), 0.0])
    T_w_end = make_transform(rotation_about_z(np.deg2rad(task.motion.yaw_deg)), offset)
    bases = _sample_base_poses(task, rng)
    # drawn last, so tasks without a tilt keep the object, goal and bases they always had
    T_w_init, obstacles = np.eye(4), ()
    if task.start.tilt_deg.high > 0:
        tilt = np.deg2rad(rng.uniform(task.start.tilt_deg.low, task.start.tilt_deg.high))
        T_w_init, obstacles = tilted_start(obj, tilt, task.start)
    return Scene(task.name, seed, obj, T_w_init, T_w_end, bases, task.instruction, task.motion.lift_m, obstacles)


def tilted_start(obj: ObjectModel, tilt: float, start: StartPose) -> tuple[np.ndarray, tuple[StaticBox, ...]]:
    """The pose of ``obj`` tipped by ``tilt`` [rad] over the foot line on its −y side, and the block under it.

    The object turns about the x-parallel line through its lowest −y points on the floor (two
    legs stay down); the block's top meets the lowest point of the object beyond that line, so
    the top's edge rests on it.
    """
    vertices = obj.mesh().vertices
    foot_y = float(vertices[vertices[:, 2] < 0.01, 1].min())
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


def _sample_base_poses(task: TaskConfig, rng: np.random.Generator) -> np.ndarray:
    """Uniform in the annulus around the object, rejecting bases too close to one another."""
    placement = task.placement
    poses: list[np.ndarray] = []
    for _ in range(1000):
        if len(poses) == task.num_robots:
            return np.array(poses)
        # uniform in area: radius from the square root of a uniform draw
        r2 = rng.uniform(placement.radius_m.low**2, placement.radius_m.high**2)
        angle = rng.uniform(-np.pi, np.pi)
        xy = np.sqrt(r2) * np.array([np.cos(angle), np.sin(angle)])
        yaw = rng.uniform(-np.pi, np.pi)
        if all(np.linalg.norm(xy - p[:2]) >= placement.min_base_separation_m for p in poses):
            poses.append(np.array([xy[0], xy[1], yaw]))
    raise StageFailure("planning_stage1", f"could not place {task.num_robots} robots in the annulus")
