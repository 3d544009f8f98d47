"""SE(3) helpers: poses are 4×4 float64 homogeneous matrices; quaternions only in adapters."""

from collabot.geometry.se3 import (
    angle_between_rotations,
    invert_transform,
    make_transform,
    quat_wxyz_from_matrix,
    rotation_about_z,
    rotation_from_approach_closing,
    rotation_from_vector,
    rotation_vector,
    tilt_angle,
    yaw_of,
)

__all__ = [
    "angle_between_rotations",
    "invert_transform",
    "make_transform",
    "quat_wxyz_from_matrix",
    "rotation_about_z",
    "rotation_from_approach_closing",
    "rotation_from_vector",
    "rotation_vector",
    "tilt_angle",
    "yaw_of",
]
