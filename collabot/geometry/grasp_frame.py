"""Gripper rotation ↔ (approach vector v, in-plane angle α), the decomposition LoGNet predicts.

Convention (GraspNet/AnyGrasp): the gripper frame has x = approach v, y = closing direction,
z = x × y. For a given v the reference closing direction is y₀ = normalise((−v_y, v_x, 0)) (the
horizontal direction perpendicular to v; (0, 1, 0) when v is vertical) and z₀ = v × y₀; the
gripper at angle α has y = cos α · y₀ + sin α · z₀. A two-finger gripper is symmetric under
α → α + π (fingers swapped), so angles are reported in [0, π).
"""

from __future__ import annotations

import numpy as np


def reference_axes(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(..., 3) reference closing directions y₀ and z₀ = v × y₀ for unit approach vectors v."""
    v = np.asarray(v, dtype=float)
    y0 = np.stack([-v[..., 1], v[..., 0], np.zeros_like(v[..., 0])], axis=-1)
    norm = np.linalg.norm(y0, axis=-1, keepdims=True)
    vertical = norm[..., 0] < 1e-9
    y0 = np.where(vertical[..., None], np.array([0.0, 1.0, 0.0]), y0 / np.maximum(norm, 1e-12))
    return y0, np.cross(v, y0)


def rotation_from_approach_angle(v: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(..., 3, 3) gripper rotations from approach vectors (..., 3) and angles (...) [rad]."""
    v = np.asarray(v, dtype=float)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    y0, z0 = reference_axes(v)
    alpha = np.asarray(alpha, dtype=float)[..., None]
    y = np.cos(alpha) * y0 + np.sin(alpha) * z0
    return np.stack([v, y, np.cross(v, y)], axis=-1)


def approach_angle_from_rotation(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Approach vectors (..., 3) and in-plane angles (...) in [0, π) of gripper rotations (..., 3, 3)."""
    R = np.asarray(R, dtype=float)
    v, y = R[..., :, 0], R[..., :, 1]
    y0, z0 = reference_axes(v)
    alpha = np.arctan2(np.sum(y * z0, axis=-1), np.sum(y * y0, axis=-1))
    return v, np.mod(alpha, np.pi)
