"""A compliant closed chain: each arm yields to its part of the interaction wrench, read at its wrist.

Position-tracking arms holding one rigid object form a stiff closed loop: any difference between
the planned and the real grasp geometry becomes a squeeze or twist that only the fingers' friction
resists. Here each robot's wrist force/torque sensor gives the wrench its gripper puts on the
object; the team shares these readings (as the distributed scheme of Liu, Ren, Song et al., arXiv
2406.05613, shares neighbours' states), and each robot takes the part of its wrench in the null
space of the grasp matrix, which does no work on the object (``collabot.sim.interaction``). An
admittance

    D ẋ_i + K x_i = −w_i^int        (force, and torque about the robot's grip site)

moves the arm's setpoint by x_i (position and rotation of the grip site, world frame), mapped to
arm joints by damped least squares on the site's Jacobian. The net wrench is left alone, so the
object still follows the plan; only the fight between the arms gives way. The law runs at the
physics rate: a first-order admittance stepped every Δt against a chain of stiffness k stays
stable only while Δt·k/D < 2, so the 50 Hz control rate would need a damping ten times larger
(a bound from the update rule; the control-rate variant was not tried).
"""

from __future__ import annotations

import mujoco
import numpy as np

from collabot.robots.index import RobotIndex
from collabot.sim.interaction import block_diagonal, interaction_projector, skew_matrices
from collabot.sim.options import ComplianceOptions

DLS_DAMPING = 0.05  # damped least squares: keeps joint offsets bounded near a singular wrist


class WristSensors:
    """Each robot's wrench on what its fingers hold, from the force/torque sensor at its wrist.

    robosuite mounts one on every gripper (``gripper{i}_right_force_ee`` / ``torque_ee`` at the
    ``ft_frame`` site): MuJoCo reports the force and torque the arm exerts on the gripper's subtree,
    in the site frame. Adding the gripper's own weight gives the fingers' wrench on the object (the
    gripper's inertia is neglected: while carrying it is small beside the grasp forces; free, as the
    arm accelerates, it reads up to 3 N).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, robots: tuple[RobotIndex, ...]) -> None:
        self.data = data

        def sensor(name: str) -> int:
            index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if index < 0:
                raise ValueError(f"the model has no wrist sensor {name!r} (robosuite's gripper mounts one)")
            return index

        force = [sensor(f"{r.body_prefixes[2]}right_force_ee") for r in robots]
        torque = [sensor(f"{r.body_prefixes[2]}right_torque_ee") for r in robots]
        self.adr = np.concatenate([np.r_[np.arange(3) + model.sensor_adr[f], np.arange(3) + model.sensor_adr[t]]
                                   for f, t in zip(force, torque, strict=True)])
        self.sites = model.sensor_objid[force].copy()
        self.bodies = model.site_bodyid[self.sites].copy()
        self.weights = model.body_subtreemass[self.bodies][:, None] * model.opt.gravity  # (N, 3)

    @property
    def readings(self) -> np.ndarray:
        """(6N,) the raw readings, robot by robot: force then torque, each in its sensor's frame."""
        return self.data.sensordata[self.adr]

    def linear_map(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) with ``A @ readings + b`` the (6N,) stacked wrenches on the object at the current
        pose: each gripper's force [N] and torque [N·m] about its ``points`` row, world frame.

        The map holds while the grippers' orientations and lever arms do, so the admittance builds
        it at the control rate and applies it every physics step as one product.
        """
        data, num = self.data, len(self.sites)
        R = data.site_xmat[self.sites].reshape(num, 3, 3)
        blocks = np.zeros((num, 6, 6))
        blocks[:, :3, :3] = blocks[:, 3:, 3:] = R
        blocks[:, 3:, :3] = skew_matrices(data.site_xpos[self.sites] - points) @ R
        gravity_torque = (skew_matrices(data.subtree_com[self.bodies] - points) @ self.weights[:, :, None])[:, :, 0]
        return block_diagonal(blocks), np.hstack([self.weights, gravity_torque]).ravel()

    def wrenches(self, points: np.ndarray) -> np.ndarray:
        """(N, 6) each gripper's force [N] and torque [N·m] about its ``points`` row on the object."""
        A, b = self.linear_map(points)
        return (A @ self.readings + b).reshape(-1, 6)


class ChainAdmittance:
    """Joint offsets that let every arm give way to its share of the interaction wrench.

    Call ``relinearize`` at the control rate and ``step`` every physics step; ``offsets`` is then
    the (N, n) addition to the arms' joint commands.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, robots: tuple[RobotIndex, ...],
                 arm_dofs: np.ndarray, options: ComplianceOptions, dt: float) -> None:
        self.model, self.data, self.dt = model, data, dt
        self.sensors = WristSensors(model, data, robots)
        self.grip_sites = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in robots])
        self.arm_dofs = arm_dofs.reshape(len(robots), -1)  # (N, n) qvel addresses of each arm
        num, n = self.arm_dofs.shape
        self.stiffness = _per_axis(options.stiffness_n_per_m, options.rotational_stiffness_nm_per_rad, num)
        self.damping = _per_axis(options.damping_ns_per_m, options.rotational_damping_nms_per_rad, num)
        self.limit = _per_axis(options.max_offset_m, np.deg2rad(options.max_offset_deg), num)
        # robot by robot: grip-site displacement [m] and rotation vector [rad], world frame
        self.pose_offset = np.zeros(6 * num)
        self.offsets = np.zeros((num, n))
        self.interaction_map = np.zeros((6 * num, 6 * num))  # sensor readings -> interaction wrenches
        self.interaction_bias = np.zeros(6 * num)
        self.joint_map = np.zeros((num * n, 6 * num))  # block-diagonal damped pseudo-inverses
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._jacobians = np.zeros((num, 6, n))

    def relinearize(self) -> None:
        """Rebuild the maps from sensor readings to interaction wrenches and from grip-site offsets
        to joint offsets at the current pose. At the control rate: they change little in 20 ms, and
        building them every step would cost more than the physics step itself."""
        points = self.data.site_xpos[self.grip_sites]
        A, b = self.sensors.linear_map(points)
        projector = interaction_projector(points)
        self.interaction_map, self.interaction_bias = projector @ A, projector @ b
        for i, (site, dofs) in enumerate(zip(self.grip_sites, self.arm_dofs, strict=True)):
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, site)
            self._jacobians[i, :3], self._jacobians[i, 3:] = self._jacp[:, dofs], self._jacr[:, dofs]
        J, Jt = self._jacobians, self._jacobians.transpose(0, 2, 1)
        self.joint_map = block_diagonal(Jt @ np.linalg.inv(J @ Jt + DLS_DAMPING**2 * np.eye(6)))

    def step(self, gain: float) -> None:
        """Advance every arm's admittance by one physics step; ``gain`` (0 … 1) scales the measured
        wrench in (0 while nothing is held: the offsets then relax back to the plan)."""
        if gain <= 0.0 and not self.pose_offset.any():
            return
        interaction = self.interaction_map @ self.sensors.readings + self.interaction_bias
        rate = (-gain * interaction - self.stiffness * self.pose_offset) / self.damping
        self.pose_offset = np.minimum(np.maximum(self.pose_offset + rate * self.dt, -self.limit), self.limit)
        self.offsets = (self.joint_map @ self.pose_offset).reshape(self.offsets.shape)


def _per_axis(linear: float, angular: float, num: int) -> np.ndarray:
    """(6N,) ``linear`` on each robot's three position axes and ``angular`` on its three rotation axes."""
    return np.tile(np.r_[[linear] * 3, [angular] * 3], num)
