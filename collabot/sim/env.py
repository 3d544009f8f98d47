"""A robosuite environment for N mobile manipulators and one large free object in a room.

robosuite's two-arm environments take exactly two robots, so this subclasses
``ManipulationEnv`` directly. The planner and the rollout share this environment's MuJoCo
model: kinematics are computed on the very model that is simulated (DESIGN.md section 3).
"""

from __future__ import annotations

import logging
import threading
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np
from robosuite.environments.manipulation.manipulation_env import ManipulationEnv
from robosuite.models.arenas import Arena
from robosuite.models.robots import RobotModel
from robosuite.models.tasks import ManipulationTask

from collabot.geometry import quat_wxyz_from_matrix
from collabot.objects import ObjectModel
from collabot.robots.assembly import GRIPPER_KP, exclude_rigid_self_contacts, set_gripper_gain, tune_base_actuators
from collabot.robots.geoms import GeomOwners
from collabot.robots.index import RobotIndex
from collabot.robots.options import RobotSpecConfig
from collabot.scene import Scene, StaticBox
from collabot.sim.object_xml import make_robosuite_object
from collabot.sim.options import SimOptions

ROOM_XML = Path(__file__).parent / "assets" / "room.xml"
# robosuite logs every controller file it loads at INFO, once per robot per environment
logging.getLogger("robosuite_logs").setLevel(logging.WARNING)
_ROBOT_MODELS = threading.Lock()


@contextmanager
def _robot_models_uncompiled() -> Iterator[None]:
    """robosuite compiles every robot's model on its own as it loads it (``RobotModel.set_mujoco_model``,
    for its whole-body IK controllers); nothing here reads that model, and the compile cost 0.15–1.6 s
    per robot, an episode's largest build cost after the scene's own. Inside this block a robot's
    model is left uncompiled. The lock keeps two threads building scenes from restoring it out of turn."""
    with _ROBOT_MODELS:
        compile_alone = RobotModel.set_mujoco_model
        RobotModel.set_mujoco_model = lambda self, mujoco_model=None: None
        try:
            yield
        finally:
            RobotModel.set_mujoco_model = compile_alone


class RoomArena(Arena):
    """8 × 8 m room with walls (PROTOCOL.md) and the scene's fixed boxes (support blocks, obstacles)."""

    def __init__(self, obstacles: Sequence[StaticBox] = ()) -> None:
        super().__init__(str(ROOM_XML))
        for box in obstacles:
            geom = ET.SubElement(self.worldbody, "geom")
            geom.set("name", box.name)
            geom.set("type", "box")
            geom.set("pos", " ".join(f"{v:.6f}" for v in box.center))
            geom.set("size", " ".join(f"{v:.6f}" for v in box.half_size))
            geom.set("rgba", "0.45 0.40 0.36 1")
            geom.set("friction", "0.8 0.005 0.0001")
            geom.set("group", "1")


class CollaborativeCarryEnv(ManipulationEnv):
    """N mobile manipulators (an arm on robosuite's Omron base, Robotiq 85 gripper) and one free object.

    Args:
        obj: the object to carry.
        T_w_o: (4, 4) initial object pose.
        base_poses: (N, 3) base mount poses (x [m], y [m], yaw [rad]); base joints start at 0.
        timestep: physics step [s].
        noslip_iterations: MuJoCo no-slip solver passes (0: off, ``SimOptions``).
        arm_self_contacts: keep the contact tests among each robot's own arm and base links.
        torso_height: height [m] the base's lift column is set to and held at.
        obstacles: fixed boxes in the room.
    """

    def __init__(
        self,
        obj: ObjectModel,
        T_w_o: np.ndarray,
        base_poses: np.ndarray,
        arm: str = "UR5e",
        base: str = "OmronMobileBase",
        gripper: str = "Robotiq85Gripper",
        timestep: float = 0.002,
        noslip_iterations: int = 0,
        arm_self_contacts: bool = False,
        torso_height: float = 0.0,
        obstacles: Sequence[StaticBox] = (),
    ) -> None:
        import robosuite.macros as macros

        macros.SIMULATION_TIMESTEP = timestep  # must be set before the model is built
        self.object_model = obj
        self.T_w_o_init = np.asarray(T_w_o, dtype=float)
        self.base_poses = np.asarray(base_poses, dtype=float)
        self.noslip_iterations = noslip_iterations
        self.arm_self_contacts = arm_self_contacts
        self.torso_height = torso_height
        self.obstacles = tuple(obstacles)
        num = len(self.base_poses)
        super().__init__(
            robots=[arm] * num,
            env_configuration="default",
            gripper_types=[gripper] * num,
            base_types=[base] * num,
            use_camera_obs=False,
            has_renderer=False,
            has_offscreen_renderer=False,
            hard_reset=False,
            ignore_done=True,
            control_freq=20,
            horizon=10**9,
            lite_physics=False,
            render_camera="overview",
        )

    @property
    def arm_name(self) -> str:
        """The arm model's name (it selects the planner's IK seeds)."""
        return self.robots[0].name

    @property
    def robot_indices(self) -> tuple[RobotIndex, ...]:
        return tuple(RobotIndex.for_robot(i, tuple(r.robot_joints)) for i, r in enumerate(self.robots))

    def _check_robot_configuration(self, robots) -> None:
        """Any number of single-arm robots is valid here."""

    def _load_robots(self) -> None:
        with _robot_models_uncompiled():
            super()._load_robots()

    def _load_model(self) -> None:
        super()._load_model()
        for robot, (x, y, yaw) in zip(self.robots, self.base_poses, strict=True):
            robot.robot_model.set_base_xpos([x, y, 0.0])
            robot.robot_model.set_base_ori([0.0, 0.0, yaw])
        self.target = make_robosuite_object(self.object_model)
        self.model = ManipulationTask(
            mujoco_arena=RoomArena(self.obstacles),
            mujoco_robots=[robot.robot_model for robot in self.robots],
            mujoco_objects=[self.target],
        )

    def _setup_references(self) -> None:
        super()._setup_references()
        self.object_body_id = self.sim.model.body_name2id(self.target.root_body)
        self.object_joint = self.target.joints[0]
        model = self.sim.model._model
        self.geom_owners = GeomOwners.from_model(model, len(self.robots), self.object_body_id)
        if not self.arm_self_contacts:  # collision bits live in the compiled model: set once
            exclude_rigid_self_contacts(model, self.geom_owners)

    def _reset_internal(self) -> None:
        super()._reset_internal()
        model = self.sim.model._model
        model.opt.noslip_iterations = self.noslip_iterations
        # The stiff base velocity loops are unstable under explicit Euler (kv·dt/I > 2 for yaw);
        # implicitfast integrates velocity-dependent actuator forces implicitly.
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        tune_base_actuators(model, self.robot_indices)
        for index in self.robot_indices:
            self.sim.data.set_joint_qpos(index.torso_joint, self.torso_height)
        self.set_gripper_gain(GRIPPER_KP)
        pose = np.concatenate([self.T_w_o_init[:3, 3], quat_wxyz_from_matrix(self.T_w_o_init[:3, :3])])
        self.sim.data.set_joint_qpos(self.object_joint, pose)
        self.sim.forward()

    def set_gripper_gain(self, kp: float) -> None:
        """Stiffness of every finger servo (the gripper's force setting)."""
        set_gripper_gain(self.sim.model._model, self.robot_indices, kp)

    def reward(self, action=None) -> float:
        """Unused: success is judged by collabot.sim.outcome, not by a reward."""
        return 0.0

    @property
    def mj_model(self) -> mujoco.MjModel:
        return self.sim.model._model

    @property
    def mj_data(self) -> mujoco.MjData:
        return self.sim.data._data

    def object_pose(self) -> np.ndarray:
        """(4, 4) current object pose in the world."""
        data = self.mj_data
        T = np.eye(4)
        T[:3, :3] = data.xmat[self.object_body_id].reshape(3, 3)
        T[:3, 3] = data.xpos[self.object_body_id]
        return T


def make_env(scene: Scene, robot: RobotSpecConfig, sim: SimOptions) -> CollaborativeCarryEnv:
    """A freshly reset environment of the scene (cameras and video render with their own
    ``mujoco.Renderer``, so robosuite's offscreen renderer is never built)."""
    env = CollaborativeCarryEnv(scene.object, scene.T_w_init, scene.base_poses, arm=robot.arm, base=robot.base,
                                gripper=robot.gripper, torso_height=robot.torso_height_m, timestep=sim.timestep_s,
                                noslip_iterations=sim.noslip_iterations,
                                arm_self_contacts=sim.arm_self_contacts, obstacles=scene.obstacles)
    env.reset()
    return env
