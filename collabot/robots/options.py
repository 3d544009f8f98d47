"""The mobile manipulator model every robot of a task uses."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from collabot.options import PositiveFloat, StrictModel


class RobotSpecConfig(StrictModel):
    """The mobile manipulator model used for every robot of a task."""

    # A 6-DoF arm on a holonomic base, 9 DoF like the paper's Mecanum base + JAKA Zu 7. The UR5e's
    # 28 N·m wrist carries a table edge; the Panda's 12 N·m wrist cannot (measured: it sags 0.2 rad).
    arm: Literal["UR5e"] = "UR5e"
    base: Literal["OmronMobileBase"] = "OmronMobileBase"
    gripper: Literal["Robotiq85Gripper"] = "Robotiq85Gripper"
    base_standoff_m: PositiveFloat = 0.6  # horizontal grasp-point-to-base distance the IK starts from
    # the lift column is held low: a lower shoulder reaches a table edge with less gravity torque
    torso_height_m: Annotated[float, Field(ge=0.0, le=0.34)] = 0.0
    # planned static torque (arm weight + payload share) must stay below this fraction of each limit
    max_torque_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = 0.8
