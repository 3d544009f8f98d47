"""The robots' settings in the assembled MuJoCo model: stiff base velocity loops, the finger
servos' stiffness (the gripper's force setting) and which of a robot's own links collide.

robosuite builds the robots' MJCF; these are the values it does not set the way a carry needs, kept
below the simulator and the planner so both read the same model.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from collabot.robots.geoms import GeomOwners
from collabot.robots.index import RobotIndex

# The Omron base's velocity actuators (gain 1000 against 250 N of joint friction) leave a
# 0.25 m/s dead band; a stiffer velocity loop stands in for a wheel controller with integral action.
BASE_VELOCITY_GAIN = 20000.0
BASE_FORCE_LIMIT = 3000.0
BASE_FOOTPRINT_RADIUS_M = 0.5  # disc round the base's yaw pivot covering its 0.84 × 0.52 m footprint
# robosuite's Robotiq 85 finger servos (kp 20) let a table edge sink about 1.3 cm in the grip;
# kp 40 roughly doubles the pinch force (NOTES.md: 100 makes the fingers curl, 40 is fine). With
# 20, two Tbl tables of three slipped out while carried and two chairs of three turned in the pinch
# instead of being laid on their backs; with 40 those two tables were carried and one of the chairs flipped.
GRIPPER_KP = 40.0
# Opened from kp 40, a finger flicked a put-down Tbl table 30 cm up and over (kp 20: it stayed);
# releasing is done at the stock stiffness, as a real gripper is set to a gentle force to let go.
GRIPPER_RELEASE_KP = 20.0


def tune_base_actuators(model: mujoco.MjModel, robots: Sequence[RobotIndex]) -> None:
    """Stiffen every base's velocity loop (gain, force and command limits)."""
    for index in robots:
        for name in index.base_actuators:
            a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            model.actuator_gainprm[a, 0] = BASE_VELOCITY_GAIN
            model.actuator_biasprm[a, 2] = -BASE_VELOCITY_GAIN
            model.actuator_forcerange[a] = (-BASE_FORCE_LIMIT, BASE_FORCE_LIMIT)
            model.actuator_ctrlrange[a] = (-1.5, 1.5)


def set_gripper_gain(model: mujoco.MjModel, robots: Sequence[RobotIndex], kp: float) -> None:
    """Stiffness of every finger servo (the gripper's force setting)."""
    for index in robots:
        for name in index.gripper_actuators:
            a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            model.actuator_gainprm[a, 0] = kp
            model.actuator_biasprm[a, 1] = -kp


def exclude_rigid_self_contacts(model: mujoco.MjModel, owners: GeomOwners) -> None:
    """Stop each robot's arm and base links from being tested against one another.

    MuJoCo filters only parent–child pairs, so every step the narrow phase ran on each robot's
    overlapping link meshes (a quarter of an N = 3 physics step) for contacts that never came: a
    census of Table III's five tasks found none in 140,000 steps, and the planner never checked
    them (``find_collisions`` skips a robot's own contacts). Each robot gets its own collision bit:
    its arm and base geoms carry it as their type and lack it in their affinity, so they still
    meet everything else: other robots, the room, the object and their own gripper, whose linkage
    and fingers touch their wrist and one another by design and keep every pair.
    """
    everything = (1 << 31) - 1
    for g in np.flatnonzero((model.geom_contype != 0) | (model.geom_conaffinity != 0)):
        robot = int(owners.owner[g])
        if robot < 0 or owners.finger[g]:
            continue
        if robot >= 30:
            raise ValueError(f"robot {robot}: at most 30 robots have their own collision bit")
        bit = 1 << (1 + robot)
        model.geom_contype[g] = bit
        model.geom_conaffinity[g] = everything & ~bit
