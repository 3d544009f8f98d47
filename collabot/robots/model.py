"""What the planner and the recorders read of a simulated scene: its compiled MuJoCo model and
where the robots and the object sit in it.

A structural type, so the planner depends on this layer only: the simulator's environment
(``collabot.sim.env.CollaborativeCarryEnv``) is one, and any other assembly of the same model can be.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np

from collabot.robots.geoms import GeomOwners
from collabot.robots.index import RobotIndex


class SimulatedScene(Protocol):
    """A compiled scene model with its current state and the indices of its robots and object."""

    @property
    def mj_model(self) -> mujoco.MjModel: ...

    @property
    def mj_data(self) -> mujoco.MjData: ...

    @property
    def robot_indices(self) -> tuple[RobotIndex, ...]: ...

    @property
    def arm_name(self) -> str: ...

    object_body_id: int
    object_joint: str
    base_poses: np.ndarray
    geom_owners: GeomOwners
