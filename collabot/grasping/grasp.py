"""Typed grasps, candidates and selections (DESIGN.md section 3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GraspPose:
    """A two-finger grasp in the object frame.

    Gripper frame (GraspNet/AnyGrasp): x = approach, y = closing direction, z = x × y, origin
    between the fingertips.

    Attributes:
        T_o_g: (4, 4) gripper pose in the object frame.
        width: distance between the two contacts [m].
        contacts: (2, 3) contact points in the object frame [m].
        normals: (2, 3) inward unit surface normals at the contacts.
    """

    T_o_g: np.ndarray
    width: float
    contacts: np.ndarray
    normals: np.ndarray

    @property
    def approach(self) -> np.ndarray:
        return self.T_o_g[:3, 0]

    @property
    def closing(self) -> np.ndarray:
        return self.T_o_g[:3, 1]


@dataclass(frozen=True)
class Candidate:
    """A numbered grasp candidate (label 1..K) shown to a selector.

    Attributes:
        label: 1-based number.
        grasp: the grasp pose.
        edge_margin: distance [m] from the grasp point to the nearest corner of the supporting
            edge; small values are less stable locally.
        view_id: the camera view the candidate belongs to.
    """

    label: int
    grasp: GraspPose
    edge_margin: float
    view_id: int = 0


@dataclass(frozen=True)
class Selection:
    """N labels chosen by a selector, with its raw answer and parse status."""

    labels: tuple[int, ...]
    selector: str
    raw_response: str
    parse_status: str
    score: float
    # the next-best label sets, best first (selectors that rank; empty for a VLM): what the planner
    # tries when the chosen set has no IK solution or no carry
    alternatives: tuple[tuple[int, ...], ...] = ()
