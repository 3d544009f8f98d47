"""Expert demonstrations for learned baselines: what the robots observe and command at the control rate.

A demonstration is a CollaBot rollout sampled at ``CONTROL_HZ``. Each step stores

* ``state`` (S,) = per robot its planning joints (base x, y, yaw, arm joints) and its gripper's
  closure (0 open … 1 closed), then the object's pose and the goal pose, each as position (3)
  and the first two columns of the rotation matrix (6; continuous, unlike Euler angles or a
  quaternion's sign), so S = N (n + 1) + 18;
* ``action`` (A,) = per robot its joint targets and gripper command, A = N (n + 1): the expert's
  commands to the joint tracker at that instant, so a policy drives the same low-level controller.

The base joints are relative to where each base was placed at reset, so a demonstration also
keeps ``placement`` (N, 3): each base's world pose (x, y, yaw) at reset. A policy observes the
state with the placement appended (``observation``): without it the robots' joints could not be
related to the object's and the goal's world poses.

On disk (HDF5, ``FORMAT``): root attributes ``format``, ``control_hz``, ``state_layout`` and
``action_layout`` (JSON lists naming each column); one group ``/data/demo_<k>`` per demonstration
with datasets ``state`` (T, S) and ``action`` (T, A) (float64) and ``placement`` (N, 3) (absent in files
recorded before placements were kept: the flow takes them from the episode's scene), and
attributes ``task``, ``seed`` and ``num_robots``. Files are written without HDF5 timestamps, so
equal demonstrations give equal bytes.
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import h5py
import mujoco
import numpy as np

from collabot.artifacts import atomic_write_bytes
from collabot.errors import ArtifactError
from collabot.pipeline.options import StageOptions
from collabot.pipeline.steps import PlannedMotion, simulate
from collabot.pipeline.summary import judge
from collabot.robots.kinematics import RobotKinematics
from collabot.scene import Scene
from collabot.scene.options import TaskConfig
from collabot.sim.env import CollaborativeCarryEnv
from collabot.sim.tracking import ROBOTIQ_CLOSED

CONTROL_HZ = 10.0
FORMAT = "collabot.demonstrations/1"
POSE_WIDTH = 9  # position and two rotation columns


@dataclass(frozen=True)
class Demonstration:
    """One recorded episode: (T, S) states and (T, A) actions at ``CONTROL_HZ``."""

    task: str
    seed: int
    num_robots: int
    state: np.ndarray
    action: np.ndarray
    placement: np.ndarray | None = None  # (N, 3) each base's world x, y, yaw at reset

    @property
    def steps(self) -> int:
        return len(self.action)


def observation(states: np.ndarray, placement: np.ndarray) -> np.ndarray:
    """(..., S + 3N) what a policy observes: state rows with the bases' placement appended."""
    states = np.asarray(states, dtype=float)
    tiled = np.broadcast_to(np.asarray(placement, dtype=float).reshape(-1), (*states.shape[:-1], placement.size))
    return np.concatenate([states, tiled], axis=-1)


def pose_vector(T: np.ndarray) -> np.ndarray:
    """(9,) position and the first two rotation columns of a (4, 4) pose."""
    return np.concatenate([T[:3, 3], T[:3, 0], T[:3, 1]])


def action_vector(q: np.ndarray, grip: np.ndarray) -> np.ndarray:
    """(N (n + 1),) action from (N, n) joint targets and (N,) gripper commands."""
    return np.concatenate([q, grip[:, None]], axis=1).reshape(-1)


def split_action(action: np.ndarray, num_robots: int) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of ``action_vector``: (N, n) joint targets and (N,) gripper commands."""
    per_robot = np.asarray(action, dtype=float).reshape(num_robots, -1)
    return per_robot[:, :-1], per_robot[:, -1]


def state_layout(num_robots: int, num_joints: int) -> list[str]:
    """Column names of the state vector."""
    joints = ["base_x", "base_y", "base_yaw", *(f"arm_{k}" for k in range(num_joints - 3))]
    pose = ["x", "y", "z", "r00", "r10", "r20", "r01", "r11", "r21"]
    return [*(f"robot{i}_{name}" for i in range(num_robots) for name in (*joints, "grip")),
            *(f"object_{p}" for p in pose), *(f"goal_{p}" for p in pose)]


def action_layout(num_robots: int, num_joints: int) -> list[str]:
    """Column names of the action vector."""
    joints = ["base_x", "base_y", "base_yaw", *(f"arm_{k}" for k in range(num_joints - 3))]
    return [f"robot{i}_{name}_target" for i in range(num_robots) for name in (*joints, "grip")]


class StateReader:
    """Reads the state vector of a running environment (the observation a policy gets)."""

    def __init__(self, env: CollaborativeCarryEnv, T_w_goal: np.ndarray) -> None:
        self.env = env
        model = env.mj_model
        self.robots = [RobotKinematics(model, index) for index in env.robot_indices]
        self.fingers = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, index.gripper_actuators[0])
                        for index in env.robot_indices]
        self.goal = pose_vector(T_w_goal)

    @property
    def num_joints(self) -> int:
        return self.robots[0].num_joints

    def read(self) -> np.ndarray:
        data = self.env.mj_data
        per_robot = [np.r_[kin.get(data), data.actuator_length[finger] / ROBOTIQ_CLOSED]
                     for kin, finger in zip(self.robots, self.fingers, strict=True)]
        return np.concatenate([*per_robot, pose_vector(self.env.object_pose()), self.goal])


class DemoRecorder:
    """A rollout's ``on_control`` observer that keeps a (state, action) pair every 1 / ``CONTROL_HZ`` s."""

    def __init__(self, env: CollaborativeCarryEnv, T_w_goal: np.ndarray, control_hz: float = CONTROL_HZ) -> None:
        self.reader = StateReader(env, T_w_goal)
        self.period = 1.0 / control_hz
        self.states: list[np.ndarray] = []
        self.actions: list[np.ndarray] = []

    def __call__(self, t: float, q: np.ndarray, grip: np.ndarray) -> None:
        # the half-step margin absorbs the floating-point drift of step × dt
        if t + 1e-9 < len(self.actions) * self.period:
            return
        self.states.append(self.reader.read())
        self.actions.append(action_vector(q, grip))

    def demonstration(self, task: str, seed: int) -> Demonstration:
        return Demonstration(task, seed, len(self.reader.robots), np.array(self.states), np.array(self.actions),
                             self.reader.env.base_poses.copy())


def demonstration_bytes(demos: Sequence[Demonstration], control_hz: float = CONTROL_HZ) -> bytes:
    """The HDF5 file of ``demos`` (layout in the module docstring) as bytes."""
    if not demos:
        raise ValueError("no demonstrations to write")
    buffer = io.BytesIO()
    first = demos[0]
    num_joints = first.action.shape[1] // first.num_robots - 1
    with h5py.File(buffer, "w", track_order=True) as file:
        file.attrs["format"] = FORMAT
        file.attrs["control_hz"] = control_hz
        file.attrs["state_layout"] = json.dumps(state_layout(first.num_robots, num_joints))
        file.attrs["action_layout"] = json.dumps(action_layout(first.num_robots, num_joints))
        group = file.create_group("data")
        for k, demo in enumerate(demos):
            if demo.state.shape[1] != first.state.shape[1] or demo.action.shape[1] != first.action.shape[1]:
                raise ValueError(f"demonstration {k} ({demo.task}, seed {demo.seed}) has other widths than the first")
            entry = group.create_group(f"demo_{k}")
            entry.create_dataset("state", data=demo.state, track_times=False)
            entry.create_dataset("action", data=demo.action, track_times=False)
            if demo.placement is not None:
                entry.create_dataset("placement", data=demo.placement, track_times=False)
            entry.attrs.update({"task": demo.task, "seed": demo.seed, "num_robots": demo.num_robots})
    return buffer.getvalue()


def write_demonstrations(path: Path | str, demos: Sequence[Demonstration], control_hz: float = CONTROL_HZ) -> Path:
    """Write ``demos`` to one HDF5 file atomically."""
    path = Path(path)
    atomic_write_bytes(path, demonstration_bytes(demos, control_hz))
    return path


def read_demonstrations(path: Path | str) -> list[Demonstration]:
    """Every demonstration of an HDF5 file written by ``write_demonstrations``.

    Raises:
        ArtifactError: the file is missing, not HDF5, or not a demonstrations file; the message names it.
    """
    path = Path(path)
    try:
        with h5py.File(path, "r") as file:
            if file.attrs.get("format") != FORMAT:
                raise ArtifactError(f"{path}: not a demonstrations file (format {file.attrs.get('format')!r})")
            groups = sorted(file["data"], key=lambda name: int(name.removeprefix("demo_")))
            return [Demonstration(str(g.attrs["task"]), int(g.attrs["seed"]), int(g.attrs["num_robots"]),
                                  g["state"][()], g["action"][()],
                                  g["placement"][()] if "placement" in g else None)
                    for g in (file["data"][n] for n in groups)]
    except (OSError, KeyError, ValueError) as error:
        raise ArtifactError(f"{path}: cannot read demonstrations ({type(error).__name__}: {error})") from error


def training_arrays(demos: Sequence[Demonstration]) -> tuple[dict[str, np.ndarray], list[int]]:
    """Concatenated observations (``"state"``: see ``observation``) and actions of ``demos``, and each
    one's exclusive end index."""
    if not demos:
        raise ValueError("no demonstrations to train on")
    if any(demo.placement is None for demo in demos):
        raise ValueError("every demonstration needs its bases' placement (Demonstration.placement)")
    ends = np.cumsum([demo.steps for demo in demos]).tolist()
    arrays = {"state": np.concatenate([observation(d.state, d.placement) for d in demos]),
              "action": np.concatenate([d.action for d in demos])}
    return arrays, ends


@dataclass(frozen=True)
class DemoAttempt:
    """One expert episode run for a demonstration: its verdict and, on success, the recorded file."""

    success: bool
    category: str
    reason: str
    steps: int
    sim_time_s: float
    file: str = ""


def record_expert(scene: Scene, motion: PlannedMotion, task: TaskConfig, stages: StageOptions,
                  store: Callable[[bytes], str], control_hz: float = CONTROL_HZ) -> DemoAttempt:
    """Roll out CollaBot's plan with a recorder attached, judge it with the experiment's checks, and
    keep the demonstration (through ``store``, which returns where the HDF5 bytes went) if it succeeded."""
    recorders: list[DemoRecorder] = []

    def observer(env: CollaborativeCarryEnv) -> DemoRecorder:
        recorders.append(DemoRecorder(env, scene.T_w_end, control_hz))
        return recorders[-1]

    record = simulate(scene, motion, task.robot, stages.sim, observer=observer, compliance=stages.compliance)
    verdict = judge(scene, task, stages, record)
    demo = recorders[0].demonstration(task.name, scene.seed)
    file = store(demonstration_bytes([demo], control_hz)) if verdict.success else ""
    return DemoAttempt(verdict.success, verdict.category, verdict.reason, demo.steps, record.sim_time_s, file)
