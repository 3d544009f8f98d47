"""Robotiq 2F-85 collision model in the gripper frame (x approach, y closing, z = x × y)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GripperModel:
    """Axis-aligned boxes of the open gripper, in the gripper frame [m].

    Attributes:
        stroke: maximum opening between the pads.
        finger_length: pad extent along the approach axis behind the grasp origin.
        finger_thickness: finger extent along the closing axis.
        finger_depth: finger extent along z.
        palm_length / palm_half_width / palm_half_depth: the body behind the fingers.
    """

    stroke: float = 0.085
    finger_length: float = 0.045
    finger_tip_extent: float = 0.008
    finger_thickness: float = 0.012
    finger_half_depth: float = 0.012
    palm_length: float = 0.12
    palm_half_width: float = 0.045
    palm_half_depth: float = 0.035

    def boxes(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(lower, upper) corners of the finger and palm boxes with the gripper fully open."""
        y0 = self.stroke / 2
        x0, x1 = -self.finger_length, self.finger_tip_extent
        fingers = [
            (np.array([x0, y0, -self.finger_half_depth]),
             np.array([x1, y0 + self.finger_thickness, self.finger_half_depth])),
            (np.array([x0, -y0 - self.finger_thickness, -self.finger_half_depth]),
             np.array([x1, -y0, self.finger_half_depth])),
        ]
        palm = (np.array([x0 - self.palm_length, -self.palm_half_width, -self.palm_half_depth]),
                np.array([x0, self.palm_half_width, self.palm_half_depth]))
        return [*fingers, palm]

    def collides(self, points_g: np.ndarray) -> bool:
        """Whether any (M, 3) point, given in the gripper frame, lies inside the open gripper."""
        return any(np.any(np.all((points_g > lower) & (points_g < upper), axis=1)) for lower, upper in self.boxes())


ROBOTIQ_2F85 = GripperModel()
