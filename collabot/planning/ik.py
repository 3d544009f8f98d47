"""Damped least-squares IK with a null-space posture task, on the simulated model.

Redundancy (10 joints for a 6-D target) is spent on staying close to a reference posture, so
a carry moves the base and keeps the arm near its grasp configuration.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from collabot.geometry import rotation_vector
from collabot.robots.kinematics import RobotKinematics

_EYE6 = np.eye(6)


@dataclass(frozen=True)
class IKResult:
    """``q`` (n,) joints, final position error [m] and orientation error [rad], success flag."""

    q: np.ndarray
    position_error: float
    rotation_error: float
    converged: bool


def pose_error(T_target: np.ndarray, T_current: np.ndarray) -> np.ndarray:
    """(6,) error: position difference [m] and rotation vector [rad], both in the world frame."""
    dp = T_target[:3, 3] - T_current[:3, 3]
    dr = rotation_vector(T_target[:3, :3] @ T_current[:3, :3].T)
    return np.concatenate([dp, dr])


def solve_ik(
    kin: RobotKinematics,
    data: mujoco.MjData,
    T_w_site: np.ndarray,
    q_start: np.ndarray,
    q_posture: np.ndarray | None = None,
    posture_weights: np.ndarray | None = None,
    max_iterations: int = 200,
    damping: float = 1e-3,
    position_tolerance: float = 1e-4,
    rotation_tolerance: float = 1e-3,
    fixed_base: bool = False,
) -> IKResult:
    """Solve for joints that put the grip site at ``T_w_site``.

    Args:
        kin: the robot's kinematics.
        data: scratch MjData (its other joints define the rest of the scene).
        T_w_site: (4, 4) target grip-site pose.
        q_start: (n,) initial guess.
        q_posture: (n,) posture the null space is pulled towards (default: ``q_start``).
        posture_weights: (n,) per-joint weight of that pull (default: arm only).
        fixed_base: hold the base joints at ``q_start``, the arm alone reaching.
    """
    q = kin.clip(np.asarray(q_start, dtype=float).copy())
    q_ref = q.copy() if q_posture is None else np.asarray(q_posture, dtype=float)
    weights = kin.weights(0.0, 1.0) if posture_weights is None else posture_weights
    # the loop runs tens of thousands of times per episode: constants made once, no per-call clips
    regulariser, identity = damping * _EYE6, np.eye(kin.num_joints)
    error = np.zeros(6)
    for _ in range(max_iterations):
        kin.set(data, q)
        error = pose_error(T_w_site, kin.site_pose(data))
        if np.linalg.norm(error[:3]) < position_tolerance and np.linalg.norm(error[3:]) < rotation_tolerance:
            break
        J = kin.jacobian(data)
        if fixed_base:
            J[:, :3] = 0.0  # no task motion on the base; the posture pull holds it at q_start
        JJt = J @ J.T + regulariser
        J_pinv = J.T @ np.linalg.solve(JJt, _EYE6)
        step = J_pinv @ np.minimum(np.maximum(error, -0.2), 0.2)
        null = (identity - J_pinv @ J) @ (0.2 * weights * (q_ref - q))
        q = kin.clip(q + step + null)
    kin.set(data, q)
    error = pose_error(T_w_site, kin.site_pose(data))
    p_err, r_err = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
    converged = p_err < 10 * position_tolerance and r_err < 10 * rotation_tolerance
    return IKResult(q, p_err, r_err, converged)
