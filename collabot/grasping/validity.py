"""Is a predicted gripper pose a physically valid grasp of the true mesh?

The Robotiq 2F-85 closes both fingers along its y axis from the open stroke; each finger stops at
the first surface it meets (ray cast from the open finger position through the grasp centre). A
pose is valid when both fingers meet the object, the closed width is within the stroke, the
closing line lies inside the friction cone at both contacts, and — with the grasp re-centred on
the two contacts, as an underactuated gripper self-centres — no other surface point lies in the
fingers, their closing sweeps or the palm (exact boxes, points every 2.5 mm: annotation's safety
margin is not required of a prediction). The first failing check names the outcome.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np
import open3d as o3d
import trimesh

from collabot.grasping.clearance import GripperClearance, raycasting_scene
from collabot.grasping.options import AnnotationOptions
from collabot.robots.gripper import ROBOTIQ_2F85, GripperModel

OUTCOMES = ("valid", "no_contact", "width", "friction_cone", "collision", "not_finite")


@dataclass(frozen=True)
class GraspChecks:
    """Per pose: the outcome (one of ``OUTCOMES``) and the closed width [m] (NaN without contacts)."""

    outcome: np.ndarray
    width: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        return self.outcome == "valid"


class GraspValidator:
    """Checks gripper poses against one mesh (ray-casting scene and clearance points built once)."""

    def __init__(self, mesh: trimesh.Trimesh, options: AnnotationOptions, rng: np.random.Generator,
                 gripper: GripperModel = ROBOTIQ_2F85):
        self.scene = raycasting_scene(mesh)
        # Exact boxes on points twice as dense as annotation's: annotation keeps a safety margin, the
        # check asks only whether the gripper physically intersects the object (to about 2.5 mm).
        self.clearance = GripperClearance(mesh, options.collision_spacing_m / 2, gripper, rng, margin=0.0,
                                          face_slope=options.friction)
        self.options, self.gripper = options, gripper

    def check(self, transforms: np.ndarray) -> GraspChecks:
        """Outcomes of gripper poses (m, 4, 4) in the mesh frame."""
        m = len(transforms)
        outcome = np.full(m, "valid", dtype=object)
        width = np.full(m, np.nan)
        finite = np.isfinite(transforms).all(axis=(1, 2))
        outcome[~finite] = "not_finite"
        T = np.where(finite[:, None, None], transforms, np.eye(4))
        center, y = T[:, :3, 3], T[:, :3, 1]
        half = self.gripper.stroke / 2
        rays = np.concatenate([np.hstack([center + half * y, -y]), np.hstack([center - half * y, y])])
        hit = self.scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))
        distance = hit["t_hit"].numpy().astype(float).reshape(2, m)
        normal = hit["primitive_normals"].numpy().astype(float).reshape(2, m, 3)
        # each finger must meet the surface before it passes the other finger's start
        touched = np.isfinite(distance).all(axis=0) & (distance.sum(axis=0) < self.gripper.stroke)
        outcome[finite & ~touched] = "no_contact"
        reach = np.where(touched, distance, half)  # a finger that met nothing closes to the centre (no inf · 0)
        contact_pos = center + (half - reach[0])[:, None] * y
        contact_neg = center - (half - reach[1])[:, None] * y
        closed = np.linalg.norm(contact_pos - contact_neg, axis=1)
        width[touched] = closed[touched]
        pending = finite & touched
        too_wide = (closed > self.gripper.stroke - self.options.width_margin_m) | (closed < self.options.min_width_m)
        outcome[pending & too_wide] = "width"
        pending &= ~too_wide
        # a finger pushing along −y (the +y finger) needs the hit face's outward normal within the cone of +y
        cos_limit = np.cos(np.arctan(self.options.friction))
        cone = (np.einsum("ij,ij->i", normal[0], y) >= cos_limit) & (np.einsum("ij,ij->i", normal[1], -y) >= cos_limit)
        outcome[pending & ~cone] = "friction_cone"
        pending &= cone
        if pending.any():
            recentred = T[pending].copy()
            recentred[:, :3, 3] = 0.5 * (contact_pos[pending] + contact_neg[pending])
            hit_elsewhere = self.clearance.collides(recentred, closed[pending] / 2)
            outcome[np.flatnonzero(pending)[hit_elsewhere]] = "collision"
        return GraspChecks(outcome, width)


@dataclass(frozen=True)
class CandidateCheck:
    """How many of a scene's candidates from one ``source`` would hold its true object: the
    selectors see only the perceived cloud, so a candidate can look good and grip nothing.

    Attributes:
        source: the candidate source (``analytic`` or ``lognet``).
        requested: K, the candidates the task asks for.
        proposed: the candidates the source gave (fewer than K when it found fewer sites).
        outcomes: per outcome of ``OUTCOMES``, how many candidates ended there (first failing check).
        failure: the stage failure that left the scene without candidates ("" when there was none).
    """

    source: str
    requested: int
    proposed: int
    outcomes: dict[str, int]
    failure: str = ""

    @property
    def valid(self) -> int:
        return self.outcomes.get("valid", 0)


def check_candidates(mesh: trimesh.Trimesh, transforms: np.ndarray, source: str, requested: int,
                     options: AnnotationOptions) -> CandidateCheck:
    """The outcome counts of candidate grasp poses (m, 4, 4) in the frame of the object's true ``mesh``."""
    outcome = (GraspValidator(mesh, options, np.random.default_rng(0)).check(transforms).outcome
               if len(transforms) else np.array([], dtype=object))
    return CandidateCheck(source, requested, len(transforms), {str(k): n for k, n in Counter(outcome).items()})
