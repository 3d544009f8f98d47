"""Sensor errors for robustness studies: noisy depth and camera poses the robots believe wrongly.

The simulator renders perfect depth and knows every camera's pose exactly; a real mast camera has
depth noise that grows with range and an extrinsic calibration that is off by centimetres and
degrees. Both are drawn from the episode's seed, so a noise level is the same experiment on every
run and every runner.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from collabot.geometry.se3 import rotation_from_vector
from collabot.perception.camera import CameraView


def noisy_depth(view: CameraView, std_m: float, rng: np.random.Generator) -> CameraView:
    """``view`` with zero-mean Gaussian noise of ``std_m`` on every pixel that hit something (a miss
    stays a miss; a pixel pushed behind the camera becomes one)."""
    if std_m <= 0:
        return view
    hit = view.depth > 0
    depth = view.depth + np.where(hit, rng.normal(0.0, std_m, view.depth.shape), 0.0)
    return dataclasses.replace(view, depth=np.where(depth > 0, depth, 0.0).astype(view.depth.dtype))


def misplaced_camera(view: CameraView, position_std_m: float, angle_std_deg: float,
                     rng: np.random.Generator) -> CameraView:
    """``view`` with the pose the robot believes: its true pose moved by a Gaussian offset of
    ``position_std_m`` per axis and turned about a random axis by a Gaussian angle of ``angle_std_deg``."""
    if position_std_m <= 0 and angle_std_deg <= 0:
        return view
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    turn = rotation_from_vector(axis * np.deg2rad(rng.normal(0.0, angle_std_deg)))
    T = view.T_w_c.copy()
    T[:3, :3] = turn @ T[:3, :3]
    T[:3, 3] = T[:3, 3] + rng.normal(0.0, position_std_m, 3)
    return dataclasses.replace(view, T_w_c=T)


def with_sensor_noise(views: Sequence[CameraView], depth_std_m: float, position_std_m: float,
                      angle_std_deg: float, rng: np.random.Generator) -> list[CameraView]:
    """Every view with its depth noise and its believed pose, drawn in view order from ``rng``."""
    return [misplaced_camera(noisy_depth(view, depth_std_m, rng), position_std_m, angle_std_deg, rng)
            for view in views]
