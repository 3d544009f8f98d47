"""Space the cameras saw through, rebuilt from the fused cloud and the camera poses."""

from __future__ import annotations

import numpy as np

from collabot.grasping.free_space import SeenFreeSpace
from collabot.perception.camera import CameraIntrinsics, look_at


def _wall(y: float = 0.0) -> np.ndarray:
    """A 1 × 1 m wall in the plane y = ``y``, sampled every 1 cm (the fusion's voxels)."""
    xs, zs = np.meshgrid(np.arange(-0.5, 0.5, 0.01), np.arange(0.0, 1.0, 0.01))
    return np.column_stack([xs.ravel(), np.full(xs.size, y), zs.ravel()])


def _camera() -> tuple[np.ndarray, CameraIntrinsics]:
    return look_at(np.array([0.0, -2.0, 0.5]), np.array([0.0, 0.0, 0.5])), CameraIntrinsics.from_fovy(320, 240, 45.0)


def test_in_front_of_a_seen_wall_is_free_and_behind_it_is_not():
    space = SeenFreeSpace(_wall(), [_camera()])
    front, behind = np.array([[0.1, -0.2, 0.5]]), np.array([[0.1, 0.2, 0.5]])
    assert space.free(front)[0] and not space.free(behind)[0]
    beside = np.array([[1.2, 0.2, 0.5]])  # the ray there misses the wall
    assert space.free(beside)[0]


def test_a_gap_in_the_cloud_is_not_a_ray_that_missed_the_object():
    wall = _wall()
    gap = (np.abs(wall[:, 0]) < 0.015) & (np.abs(wall[:, 2] - 0.5) < 0.015)
    space = SeenFreeSpace(wall[~gap], [_camera()])
    assert not space.free(np.array([[0.0, 0.05, 0.5]]))[0]  # behind the hole: unknown, not free


def test_without_cameras_nothing_is_seen_free():
    assert not SeenFreeSpace(_wall(), []).free(np.zeros((1, 3)))[0]
