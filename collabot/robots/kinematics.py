"""Forward kinematics and Jacobians of one robot on the simulated MuJoCo model.

The planner works on a private ``MjData`` of the environment's own ``MjModel``, so what is
planned is kinematically what is simulated (no second URDF).
"""

from __future__ import annotations

import mujoco
import numpy as np

from collabot.robots.index import RobotIndex

# robosuite's grip site has z = approach and x = closing; ours (GraspNet) has x = approach,
# y = closing. R_site = R_grasp @ SITE_FROM_GRASP.
SITE_FROM_GRASP = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


class RobotKinematics:
    """FK, Jacobian and limits of robot ``index`` over its planning joints (base x, y, yaw, then the arm).

    Args:
        model: the environment's MuJoCo model (read only).
        index: names of the robot's joints and sites.
    """

    def __init__(self, model: mujoco.MjModel, index: RobotIndex) -> None:
        self.model = model
        self.index = index
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in index.planning_joints]
        self.qpos_addr = np.array([model.jnt_qposadr[j] for j in ids])
        self.dof_addr = np.array([model.jnt_dofadr[j] for j in ids])
        limited = np.array([model.jnt_limited[j] for j in ids], dtype=bool)
        ranges = np.array([model.jnt_range[j] for j in ids])
        self.lower = np.where(limited, ranges[:, 0], -np.inf)
        self.upper = np.where(limited, ranges[:, 1], np.inf)
        self.site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, index.grip_site)
        actuators = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in index.arm_actuators]
        self.arm_torque_limits = np.array([model.actuator_ctrlrange[a, 1] for a in actuators])
        self.num_joints = len(ids)
        self._jacp, self._jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))

    def weights(self, base: float, arm: float) -> np.ndarray:
        """(n,) per-joint weights: ``base`` for base x, y, yaw and ``arm`` for every arm joint."""
        return np.r_[np.full(3, base), np.full(self.num_joints - 3, arm)]

    def set(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Write the (n,) planning joints into ``data.qpos`` and update kinematics."""
        data.qpos[self.qpos_addr] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)

    def get(self, data: mujoco.MjData) -> np.ndarray:
        """(n,) planning joints read from ``data.qpos``."""
        return data.qpos[self.qpos_addr].copy()

    def site_pose(self, data: mujoco.MjData) -> np.ndarray:
        """(4, 4) grip-site pose in the world (robosuite's site axes) for the kinematics in ``data``."""
        T = np.eye(4)
        T[:3, :3] = data.site_xmat[self.site_id].reshape(3, 3)
        T[:3, 3] = data.site_xpos[self.site_id]
        return T

    def jacobian(self, data: mujoco.MjData) -> np.ndarray:
        """(6, n) site Jacobian: rows 0–2 linear [m/unit], rows 3–5 angular [rad/unit], world frame."""
        jacp, jacr = self._jacp, self._jacr  # mj_jacSite writes every entry
        mujoco.mj_jacSite(self.model, data, jacp, jacr, self.site_id)
        return np.vstack([jacp[:, self.dof_addr], jacr[:, self.dof_addr]])

    def static_torque_fraction(self, data: mujoco.MjData, q: np.ndarray, payload_n: float) -> float:
        """Largest |arm torque| / limit needed to hold ``q`` still while lifting ``payload_n`` [N] at the grip site.

        Gravity and the payload only: the dynamic share is left to the timing's speed limits.
        """
        self.set(data, q)
        data.qvel[:] = 0.0
        mujoco.mj_rne(self.model, data, 0, data.qfrc_bias)
        jacp = np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, data, jacp, None, self.site_id)
        arm = self.dof_addr[3:]
        torque = data.qfrc_bias[arm] + jacp[:, arm].T @ np.array([0.0, 0.0, payload_n])
        return float(np.max(np.abs(torque) / self.arm_torque_limits))

    def clip(self, q: np.ndarray) -> np.ndarray:
        """Clamp to joint limits (unlimited base joints pass through)."""
        return np.minimum(np.maximum(q, self.lower), self.upper)


def grasp_to_site(T_w_g: np.ndarray) -> np.ndarray:
    """Convert a gripper pose in our convention to the robosuite grip-site pose."""
    T = T_w_g.copy()
    T[:3, :3] = T_w_g[:3, :3] @ SITE_FROM_GRASP
    return T
