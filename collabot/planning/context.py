"""The planner's view of one scene: the simulated model, a scratch MjData and per-robot kinematics."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from collabot.geometry import quat_wxyz_from_matrix
from collabot.robots.geoms import GeomOwners, find_collisions
from collabot.robots.kinematics import RobotKinematics
from collabot.robots.model import SimulatedScene

PARKING_M = 50.0  # [m] where robots not yet placed wait, far outside any room


@dataclass
class PlanningContext:
    """Model, scratch data and kinematics shared by IK, stage 1 and stage 2.

    Attributes:
        model: the environment's MuJoCo model (read only).
        data: scratch data the planner may overwrite freely.
        robots: kinematics of each robot.
        q_home: (N, n) initial planning-joint values of each robot.
        base_mounts: (N, 3) mount pose (x, y, yaw) each robot's base joints are relative to.
        owners: geom ownership for collision checks.
        object_qpos: address of the object's free joint in ``qpos``.
        arm: the arm model's name (selects IK seeds).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    robots: list[RobotKinematics]
    q_home: np.ndarray
    base_mounts: np.ndarray
    owners: GeomOwners
    object_qpos: int
    arm: str

    @classmethod
    def from_env(cls, env: SimulatedScene) -> PlanningContext:
        """The planner's view of ``env``'s model, with a scratch copy of its current state."""
        model = env.mj_model
        data = mujoco.MjData(model)
        data.qpos[:] = env.mj_data.qpos
        robots = [RobotKinematics(model, index) for index in env.robot_indices]
        q_home = np.array([kin.get(data) for kin in robots])
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, env.object_joint)
        return cls(model, data, robots, q_home, env.base_poses.copy(), env.geom_owners, int(model.jnt_qposadr[joint]),
                   env.arm_name)

    def set_object(self, T_w_o: np.ndarray) -> None:
        """Place the object at (4, 4) ``T_w_o`` in the scratch data."""
        self.data.qpos[self.object_qpos:self.object_qpos + 3] = T_w_o[:3, 3]
        self.data.qpos[self.object_qpos + 3:self.object_qpos + 7] = quat_wxyz_from_matrix(T_w_o[:3, :3])

    def collisions(self, q: np.ndarray, T_w_o: np.ndarray, grasping: bool) -> list[str]:
        """Forbidden contacts with robots at (N, n) ``q`` and the object at ``T_w_o``."""
        for kin, q_i in zip(self.robots, q, strict=True):
            self.data.qpos[kin.qpos_addr] = q_i
        self.set_object(T_w_o)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        return find_collisions(self.model, self.data, self.owners, grasping)

    def parked(self) -> np.ndarray:
        """(N, n) the home joints with every base moved out of the room, 3 m apart: the robots
        grasp IK has not placed yet, which will leave home before the others arrive (stage 1
        orders the moves), so they are no obstacle to where a placed robot stands."""
        q = self.q_home.copy()
        for i in range(len(self.robots)):
            q[i, :3] = self.base_joints(i, np.array([PARKING_M + 3.0 * i, PARKING_M, 0.0]))
        return q

    def base_world(self, i: int, q_base: np.ndarray) -> np.ndarray:
        """(3,) world (x, y, yaw) of robot ``i``'s base body for base joints (forward, side, yaw).

        The two slides act in the mount frame (robosuite's "forward" slides along the mount's y
        axis) and the yaw hinge turns about a pivot offset from the body origin.
        """
        x0, y0, yaw0 = self.base_mounts[i]
        axes, pivot = self._base_geometry(i)
        local = axes @ q_base[:2] + pivot - _rot2(q_base[2]) @ pivot
        xy = np.array([x0, y0]) + _rot2(yaw0) @ local
        return np.array([xy[0], xy[1], yaw0 + q_base[2]])

    def base_joints(self, i: int, pose_w: np.ndarray) -> np.ndarray:
        """(3,) base joints that put robot ``i``'s base body at world (x, y, yaw); yaw wrapped to ±π."""
        x0, y0, yaw0 = self.base_mounts[i]
        axes, pivot = self._base_geometry(i)
        q_yaw = (pose_w[2] - yaw0 + np.pi) % (2 * np.pi) - np.pi
        local = _rot2(yaw0).T @ (np.asarray(pose_w[:2]) - np.array([x0, y0]))
        slides = np.linalg.solve(axes, local - pivot + _rot2(q_yaw) @ pivot)
        return np.array([slides[0], slides[1], q_yaw])

    def pivot_world(self, i: int, q_base: np.ndarray) -> np.ndarray:
        """(2,) world position of robot ``i``'s yaw pivot (the centre of its base footprint)."""
        x0, y0, yaw0 = self.base_mounts[i]
        axes, pivot = self._base_geometry(i)
        return np.array([x0, y0]) + _rot2(yaw0) @ (axes @ q_base[:2] + pivot)

    def base_joints_at_pivot(self, i: int, pivot_xy: np.ndarray, yaw: float) -> np.ndarray:
        """(3,) base joints placing robot ``i``'s pivot at ``pivot_xy`` with world heading ``yaw`` (unwrapped)."""
        x0, y0, yaw0 = self.base_mounts[i]
        axes, pivot = self._base_geometry(i)
        slides = np.linalg.solve(axes, _rot2(yaw0).T @ (np.asarray(pivot_xy) - [x0, y0]) - pivot)
        return np.array([slides[0], slides[1], yaw - yaw0])

    def _base_geometry(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(2, 2) slide axes (columns: forward, side) and (2,) yaw pivot, in the mount frame."""
        names = self.robots[i].index.base_joints
        ids = [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in names]
        axes = np.column_stack([self.model.jnt_axis[ids[0]][:2], self.model.jnt_axis[ids[1]][:2]])
        return axes, self.model.jnt_pos[ids[2]][:2].copy()


def _rot2(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])
