"""Homogeneous transforms and rotations.

Naming: ``T_a_b`` maps coordinates in frame b to frame a (so ``T_w_o`` is the object in the
world). Rotation matrices are (3, 3), transforms (4, 4), both float64.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def make_transform(rotation: np.ndarray | None = None, translation: np.ndarray | None = None) -> np.ndarray:
    """Build a (4, 4) transform from a (3, 3) rotation and a (3,) translation [m]."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def invert_transform(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform without a general matrix inverse."""
    R, p = T[:3, :3], T[:3, 3]
    return make_transform(R.T, -R.T @ p)


def rotation_about_z(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` [rad] about the z axis."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_from_approach_closing(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """Gripper rotation in the GraspNet convention: x = approach, y = closing, z = x × y.

    ``closing`` is orthogonalised against ``approach``, so nearly orthogonal inputs are fine.
    """
    x = approach / np.linalg.norm(approach)
    y = closing - np.dot(closing, x) * x
    norm = np.linalg.norm(y)
    if norm < 1e-9:
        raise ValueError("closing direction is parallel to the approach direction")
    y = y / norm
    return np.column_stack([x, y, np.cross(x, y)])


def angle_between_rotations(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic angle [rad] between two rotations."""
    cos = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.arccos(min(max(cos, -1.0), 1.0)))


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """(3,) axis × angle [rad] of the rotation matrix ``R`` (its log map).

    Closed form, about 10× faster than a scipy ``Rotation`` round trip, which matters inside IK
    loops; near π, where the skew part vanishes, the axis comes from the symmetric part.
    """
    cos = min(max((np.trace(R) - 1.0) / 2.0, -1.0), 1.0)  # np.clip costs more than the rest on a scalar
    angle = float(np.arccos(cos))
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-6:
        return 0.5 * skew  # first order: sin θ ≈ θ
    if np.pi - angle > 1e-4:
        return angle / (2.0 * np.sin(angle)) * skew
    axis = np.sqrt(np.maximum((np.diag(R) + 1.0) / 2.0, 0.0))
    k = int(np.argmax(axis))
    signs = np.sign(np.where(np.arange(3) == k, 1.0, R[k] + R[:, k]))  # off-diagonals fix the signs
    axis = axis * np.where(signs == 0, 1.0, signs)
    return angle * axis / np.linalg.norm(axis)


def rotation_from_vector(v: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of axis × angle ``v`` [rad] (the exp map, Rodrigues' formula; inverse of ``rotation_vector``)."""
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    k = np.asarray(v) / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def yaw_of(R: np.ndarray) -> float:
    """Heading [rad] of a rotation's x axis projected on the floor."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def tilt_angle(R: np.ndarray) -> float:
    """Angle [rad] between a body's z axis and the world's z axis."""
    return float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))


def quat_wxyz_from_matrix(R: np.ndarray) -> np.ndarray:
    """MuJoCo-order quaternion (w, x, y, z) of a (3, 3) rotation."""
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])
