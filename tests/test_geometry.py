"""SE(3) helpers."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from collabot.geometry import (
    angle_between_rotations,
    invert_transform,
    make_transform,
    quat_wxyz_from_matrix,
    rotation_about_z,
    rotation_from_approach_closing,
    tilt_angle,
    yaw_of,
)


def test_invert_transform_is_inverse():
    rng = np.random.default_rng(0)
    T = make_transform(Rotation.random(random_state=1).as_matrix(), rng.normal(size=3))
    np.testing.assert_allclose(invert_transform(T) @ T, np.eye(4), atol=1e-12)


def test_gripper_rotation_follows_graspnet_convention():
    R = rotation_from_approach_closing(np.array([1.0, 0.0, 0.0]), np.array([0.1, 0.0, 1.0]))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(R[:, 0], [1, 0, 0])
    np.testing.assert_allclose(R[:, 1], [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(R[:, 2], np.cross(R[:, 0], R[:, 1]))
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_parallel_closing_is_rejected():
    with pytest.raises(ValueError, match="parallel"):
        rotation_from_approach_closing(np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]))


def test_angles():
    R = rotation_about_z(0.3)
    assert yaw_of(R) == pytest.approx(0.3)
    assert angle_between_rotations(np.eye(3), R) == pytest.approx(0.3)
    assert tilt_angle(R) == pytest.approx(0.0)
    tilted = Rotation.from_euler("x", 0.2).as_matrix()
    assert tilt_angle(tilted) == pytest.approx(0.2)


def test_quaternion_is_wxyz():
    q = quat_wxyz_from_matrix(rotation_about_z(np.pi / 2))
    np.testing.assert_allclose(q, [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12)


def test_rotation_vector_matches_scipy_including_near_pi_and_identity():
    from scipy.spatial.transform import Rotation

    from collabot.geometry import rotation_vector

    rng = np.random.default_rng(0)
    for angle in [*rng.uniform(0.0, np.pi, 200), 0.0, 1e-8, np.pi - 1e-6, np.pi]:
        axis = rng.normal(size=3)
        vector = angle * axis / np.linalg.norm(axis)
        got = rotation_vector(Rotation.from_rotvec(vector).as_matrix())
        # at exactly π the axis sign is arbitrary: both ±v are the same rotation
        assert min(np.linalg.norm(got - vector), np.linalg.norm(got + vector) if angle > 3.14 else 1.0) < 1e-5
