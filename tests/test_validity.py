"""Physical validity of gripper poses on a true mesh: the annotated grasps pass, broken poses fail for their reason."""

from __future__ import annotations

import numpy as np
import trimesh

from collabot.data.annotate import annotate_grasps
from collabot.grasping.options import AnnotationOptions
from collabot.grasping.validity import GraspValidator

OPTIONS = AnnotationOptions(surface_samples=800, max_grasps=60, pairs=0)


def test_annotated_grasps_are_valid_and_perturbed_ones_fail_for_their_reason():
    board = trimesh.creation.box(extents=[0.6, 0.4, 0.03])
    grasps = annotate_grasps(board, OPTIONS, np.random.default_rng(0))
    validator = GraspValidator(board, OPTIONS, np.random.default_rng(1))
    checks = validator.check(grasps.transforms)
    assert checks.valid.mean() >= 0.95, dict(zip(*np.unique(checks.outcome, return_counts=True), strict=True))
    np.testing.assert_allclose(checks.width[checks.valid], grasps.widths[checks.valid], atol=1e-4)

    far = grasps.transforms.copy()
    far[:, :3, 3] += np.array([0.0, 0.0, 1.0])  # a metre above the board: the fingers close on air
    assert set(validator.check(far).outcome) == {"no_contact"}

    inside = np.tile(np.eye(4), (1, 1, 1))
    inside[0, :3, :3] = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # closing along world z, approach +x
    inside[0, :3, 3] = [0.0, 0.0, 0.0]  # the middle of the board: the palm sits inside it
    assert validator.check(inside).outcome[0] == "collision"

    tilted = np.tile(np.eye(4), (1, 1, 1))
    angle = np.radians(60)  # the closing line 60° off the face normal, outside μ = 0.5's 26.6° cone
    tilted[0, :3, 0] = [np.cos(angle), 0.0, np.sin(angle)]
    tilted[0, :3, 1] = [-np.sin(angle), 0.0, np.cos(angle)]
    tilted[0, :3, 2] = np.cross(tilted[0, :3, 0], tilted[0, :3, 1])
    tilted[0, :3, 3] = [0.29, 0.0, 0.0]
    assert validator.check(tilted).outcome[0] in ("friction_cone", "width")

    assert validator.check(np.full((1, 4, 4), np.nan)).outcome[0] == "not_finite"
