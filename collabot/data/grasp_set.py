"""The annotated grasps of one object: single antipodal grasps and the dual-grasp pairs built from them.

DA² files store only pairs (two grasps per row); the annotation keeps the single grasps as the
primary data, because local samples are made per grasp, and pairs index into them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

QUALITY_KEYS = ("force_closure", "dexterity", "torque_optimization")
"""Pair-quality figures, computed from first principles (``collabot.grasping.metrics``):
``force_closure`` = ω (relaxed force closure, lower is better), ``dexterity`` = MSV = σ_min(G)
(higher is better), ``torque_optimization`` = f_max [N] for the object's weight (lower is better,
NaN when infeasible)."""


@dataclass(frozen=True)
class GraspSet:
    """Grasps on one object, in its normalised mesh frame [m].

    Gripper frame (GraspNet/AnyGrasp): x = approach, y = closing direction, z = x × y, origin at the
    midpoint of the two contacts.

    Attributes:
        transforms: (N, 4, 4) gripper poses in the object frame.
        contacts: (N, 2, 3) contact points; contact 0 lies on the +y finger side.
        normals: (N, 2, 3) inward unit surface normals at the contacts (NaN when unknown, as in
            real DA² files, which do not store normals).
        widths: (N,) distance between the two contacts.
        pairs: (M, 2) indices into the single grasps: the dual grasps.
        pair_quality: name → (M,) figures, keys as ``QUALITY_KEYS``.
    """

    transforms: np.ndarray
    contacts: np.ndarray
    normals: np.ndarray
    widths: np.ndarray
    pairs: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    pair_quality: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.widths)

    @property
    def approach(self) -> np.ndarray:
        """(N, 3) approach vectors v (gripper x axis)."""
        return self.transforms[:, :3, 0]

    @property
    def closing(self) -> np.ndarray:
        """(N, 3) closing directions (gripper y axis)."""
        return self.transforms[:, :3, 1]

    @property
    def centers(self) -> np.ndarray:
        """(N, 3) grasp centres (gripper origin)."""
        return self.transforms[:, :3, 3]
