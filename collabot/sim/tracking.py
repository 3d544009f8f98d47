"""Joint-level tracking of a planned trajectory at the physics rate (the paper's PID execution).

Arms: computed-torque PD with integral action on the arm's block of the mass matrix plus
MuJoCo's bias forces (gravity, Coriolis) plus a payload feed-forward Jᵀf once the object is held
(each gripper expects its share of the object's weight, as a real controller is told its payload).
Bases: velocity feed-forward plus a PI position loop into robosuite's velocity actuators.
Torso: held by PD with gravity compensation.
Grippers: robosuite's Robotiq 85 position servos (0 open … 0.8 closed).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from collabot.sim.env import CollaborativeCarryEnv

ROBOTIQ_CLOSED = 0.8


@dataclass(frozen=True)
class TrackingGains:
    """Gains: arm stiffness [1/s²] and damping [1/s], integral [1/s³], base position gain [1/s]."""

    arm_kp: float = 2500.0
    arm_kd: float = 100.0
    arm_ki: float = 2000.0
    integral_limit: float = 0.02
    base_kp: float = 8.0
    base_ki: float = 4.0
    torso_kp: float = 20000.0
    torso_kd: float = 2000.0


class JointTracker:
    """Computes and writes actuator commands for every robot each physics step."""

    def __init__(self, env: CollaborativeCarryEnv, gains: TrackingGains = TrackingGains()) -> None:
        model = env.mj_model
        self.model, self.data, self.gains = model, env.mj_data, gains

        def joint_addr(names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
            return np.array([model.jnt_qposadr[j] for j in ids]), np.array([model.jnt_dofadr[j] for j in ids])

        def actuators(names: tuple[str, ...]) -> np.ndarray:
            return np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names])

        robots = env.robot_indices
        self.arm_q, self.arm_v = zip(*(joint_addr(r.arm_joints) for r in robots), strict=True)
        self.base_q, self.base_v = zip(*(joint_addr(r.base_joints) for r in robots), strict=True)
        self.torso_q, self.torso_v = zip(*(joint_addr((r.torso_joint,)) for r in robots), strict=True)
        self.arm_act = [actuators(r.arm_actuators) for r in robots]
        self.base_act = [actuators(r.base_actuators) for r in robots]
        self.torso_act = [actuators((r.torso_actuator,)) for r in robots]
        self.grip_act = [actuators(r.gripper_actuators) for r in robots]
        self.torso_hold = [self.data.qpos[a].copy() for a in self.torso_q]
        self.integral = [np.zeros(len(a)) for a in self.arm_q]
        self.base_integral = [np.zeros(3) for _ in robots]
        self.sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in robots]
        self.mass = np.zeros((model.nv, model.nv))
        self.payload_torque = [np.zeros(len(a)) for a in self.arm_q]
        self._jacp = np.zeros((3, model.nv))

    def update_dynamics(self, payload_forces: np.ndarray) -> None:
        """Refresh the mass matrix and payload torques (at the control rate, not every physics step).

        Args:
            payload_forces: (N, 3) force [N] each gripper must exert on the object (world frame).
        """
        mujoco.mj_fullM(self.model, self.mass, self.data.qM)
        for i, site in enumerate(self.sites):
            if not np.any(payload_forces[i]):
                self.payload_torque[i][:] = 0.0
                continue
            mujoco.mj_jacSite(self.model, self.data, self._jacp, None, site)
            self.payload_torque[i] = self._jacp[:, self.arm_v[i]].T @ payload_forces[i]

    def apply(self, q_des: np.ndarray, qd_des: np.ndarray, grip: np.ndarray, dt: float) -> None:
        """Write commands tracking (N, n) ``q_des`` / ``qd_des`` with (N,) gripper commands."""
        g, data = self.gains, self.data
        for i in range(len(self.arm_q)):
            qa, va = self.arm_q[i], self.arm_v[i]
            error = q_des[i, 3:] - data.qpos[qa]
            self.integral[i] = np.clip(self.integral[i] + error * dt, -g.integral_limit, g.integral_limit)
            acc = g.arm_kp * error + g.arm_kd * (qd_des[i, 3:] - data.qvel[va]) + g.arm_ki * self.integral[i]
            torque = self.mass[np.ix_(va, va)] @ acc + data.qfrc_bias[va] + self.payload_torque[i]
            data.ctrl[self.arm_act[i]] = torque
            base_error = q_des[i, :3] - data.qpos[self.base_q[i]]
            self.base_integral[i] = np.clip(self.base_integral[i] + base_error * dt, -0.01, 0.01)
            data.ctrl[self.base_act[i]] = qd_des[i, :3] + g.base_kp * base_error + g.base_ki * self.base_integral[i]
            tv = self.torso_v[i]
            data.ctrl[self.torso_act[i]] = (g.torso_kp * (self.torso_hold[i] - data.qpos[self.torso_q[i]])
                                            - g.torso_kd * data.qvel[tv] + data.qfrc_bias[tv])
            data.ctrl[self.grip_act[i]] = ROBOTIQ_CLOSED * grip[i]
