"""Names of each robot's joints, actuators and sites in the assembled model, by robot number.

robosuite prefixes every robot's elements with its number (``robot0_``, ``mobilebase0_``,
``gripper0_``); this is the one place that spelling lives, for the simulator, the planner and the
recorders alike.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotIndex:
    """Names and MuJoCo indices of robot ``i``'s joints, actuators and grip site."""

    index: int
    base_joints: tuple[str, str, str]
    torso_joint: str
    arm_joints: tuple[str, ...]
    base_actuators: tuple[str, str, str]
    torso_actuator: str
    arm_actuators: tuple[str, ...]
    gripper_actuators: tuple[str, str]
    grip_site: str
    body_prefixes: tuple[str, ...]

    @classmethod
    def for_robot(cls, i: int, arm_joints: tuple[str, ...]) -> RobotIndex:
        base = f"mobilebase{i}_"
        return cls(
            index=i,
            base_joints=(f"{base}joint_mobile_forward", f"{base}joint_mobile_side", f"{base}joint_mobile_yaw"),
            torso_joint=f"{base}joint_torso_height",
            arm_joints=arm_joints,
            base_actuators=(f"{base}actuator_mobile_forward", f"{base}actuator_mobile_side",
                            f"{base}actuator_mobile_yaw"),
            torso_actuator=f"{base}actuator_torso_height",
            arm_actuators=tuple(f"robot{i}_torq_j{k}" for k in range(1, len(arm_joints) + 1)),
            gripper_actuators=(f"gripper{i}_right_finger_1", f"gripper{i}_right_finger_2"),
            grip_site=f"gripper{i}_right_grip_site",
            body_prefixes=(base, f"robot{i}_", f"gripper{i}_"),
        )

    @property
    def planning_joints(self) -> tuple[str, ...]:
        """The joints the planner moves: base x, y, yaw and the arm joints (the torso is held)."""
        return (*self.base_joints, *self.arm_joints)
