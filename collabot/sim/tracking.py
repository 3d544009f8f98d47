"""Joint-level tracking of a planned trajectory at the physics rate (the paper's PID execution).

Arms: computed-torque PD with integral action on the arm's block of the mass matrix plus
MuJoCo's bias forces (gravity, Coriolis) plus a payload feed-forward Jᵀf once the object is held
(each gripper expects its share of the object's weight, as a real controller is told its payload).
Bases: velocity feed-forward plus a PI position loop into robosuite's velocity actuators.
Torso: held by PD with gravity compensation.
Grippers: robosuite's Robotiq 85 position servos (0 open … 0.8 closed).

The law runs every physics step for every robot at once: each quantity of all robots is gathered
into one vector by precomputed addresses, so a step costs a dozen array operations and one small
product per arm (N = 3: 51 µs a step; the per-robot loop it replaces took 174 µs beside a 408 µs
physics step holding still), with the same arithmetic, so the rollout is bitwise what it was.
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
    base_integral_limit: float = 0.01
    torso_kp: float = 20000.0
    torso_kd: float = 2000.0


class JointTracker:
    """Computes and writes actuator commands for every robot each physics step."""

    def __init__(self, env: CollaborativeCarryEnv, gains: TrackingGains = TrackingGains()) -> None:
        model = env.mj_model
        self.model, self.data, self.gains = model, env.mj_data, gains

        def joints(names: list[str]) -> tuple[np.ndarray, np.ndarray]:
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
            return model.jnt_qposadr[ids].copy(), model.jnt_dofadr[ids].copy()

        def actuators(names: list[str]) -> np.ndarray:
            return np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names])

        robots = env.robot_indices
        self.num_robots = len(robots)
        # every robot's arm, base and torso addresses, robot by robot: rows of (N, n) commands
        # flattened in C order line up with these
        self.arm_q, self.arm_v = joints([n for r in robots for n in r.arm_joints])
        self.base_q, self.base_v = joints([n for r in robots for n in r.base_joints])
        self.torso_q, self.torso_v = joints([r.torso_joint for r in robots])
        self.arm_act = actuators([n for r in robots for n in r.arm_actuators])
        self.base_act = actuators([n for r in robots for n in r.base_actuators])
        self.torso_act = actuators([r.torso_actuator for r in robots])
        self.grip_act = actuators([n for r in robots for n in r.gripper_actuators]).reshape(self.num_robots, -1)
        self.arm_dofs = len(robots[0].arm_joints)
        self.torso_hold = self.data.qpos[self.torso_q].copy()
        self.integral = np.zeros(len(self.arm_q))
        self.base_integral = np.zeros(len(self.base_q))
        self.sites = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, r.grip_site) for r in robots]
        self._mass = np.zeros((model.nv, model.nv))
        # each arm's block of the mass matrix, gathered at the control rate; the products stay one
        # per robot (a block-diagonal product rounds differently, and the rollout is chaotic enough
        # for a last-bit difference to move a marginal episode's outcome)
        n = self.arm_dofs
        self._arm_blocks = [np.ix_(self.arm_v[i * n:(i + 1) * n], self.arm_v[i * n:(i + 1) * n])
                            for i in range(self.num_robots)]
        self.arm_mass = [np.zeros((n, n)) for _ in robots]
        self.payload_torque = np.zeros(len(self.arm_v))
        self._jacp = np.zeros((3, model.nv))

    @property
    def command_qpos(self) -> np.ndarray:
        """(N, 3 + n) ``qpos`` addresses of the joints a command row sets (base, then arm)."""
        return np.hstack([self.base_q.reshape(self.num_robots, -1), self.arm_q.reshape(self.num_robots, -1)])

    def update_dynamics(self, payload_forces: np.ndarray) -> None:
        """Refresh the arms' mass matrix and payload torques (at the control rate, not every physics step).

        Args:
            payload_forces: (N, 3) force [N] each gripper must exert on the object (world frame).
        """
        mujoco.mj_fullM(self.model, self._mass, self.data.qM)
        for block, index in zip(self.arm_mass, self._arm_blocks, strict=True):
            block[:] = self._mass[index]
        n = self.arm_dofs
        for i, site in enumerate(self.sites):
            torque = self.payload_torque[i * n:(i + 1) * n]
            if not np.any(payload_forces[i]):
                torque[:] = 0.0
                continue
            mujoco.mj_jacSite(self.model, self.data, self._jacp, None, site)
            torque[:] = self._jacp[:, self.arm_v[i * n:(i + 1) * n]].T @ payload_forces[i]

    def apply(self, q_des: np.ndarray, qd_des: np.ndarray, grip: np.ndarray, dt: float) -> None:
        """Write commands tracking (N, n) ``q_des`` / ``qd_des`` with (N,) gripper commands."""
        g, data, n = self.gains, self.data, self.arm_dofs
        qpos, qvel, bias, ctrl = data.qpos, data.qvel, data.qfrc_bias, data.ctrl
        error = q_des[:, 3:3 + n].ravel() - qpos[self.arm_q]
        self.integral = np.minimum(np.maximum(self.integral + error * dt, -g.integral_limit), g.integral_limit)
        acc = g.arm_kp * error + g.arm_kd * (qd_des[:, 3:3 + n].ravel() - qvel[self.arm_v]) + g.arm_ki * self.integral
        inertial = np.concatenate([block @ a for block, a in zip(self.arm_mass, acc.reshape(self.num_robots, n),
                                                                 strict=True)])
        ctrl[self.arm_act] = inertial + bias[self.arm_v] + self.payload_torque
        base_error = q_des[:, :3].ravel() - qpos[self.base_q]
        limit = g.base_integral_limit
        self.base_integral = np.minimum(np.maximum(self.base_integral + base_error * dt, -limit), limit)
        ctrl[self.base_act] = qd_des[:, :3].ravel() + g.base_kp * base_error + g.base_ki * self.base_integral
        ctrl[self.torso_act] = (g.torso_kp * (self.torso_hold - qpos[self.torso_q])
                                - g.torso_kd * qvel[self.torso_v] + bias[self.torso_v])
        ctrl[self.grip_act] = ROBOTIQ_CLOSED * grip[:, None]
