"""An analytic antipodal sampler on a local point-cloud crop: the no-learning baseline for LoGNet.

Given only the crop (camera frame, centred on the reference point p, camera at −p), it estimates
normals (open3d, oriented toward the camera), takes seen points near p as first contacts, looks
for a partner point on the line along the inward normal within the stroke whose normal opposes
inside the friction cone — or, when the opposite face is unseen (the usual case for one view of
a large object), infers it from the rim beside the seen face, as the first episode's table-top
sampler does — and keeps the first approach about that closing line for which the open gripper
holds no crop point. It returns the grasp nearest to p, or NaN when none is found.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from collabot.grasping.clearance import GripperClearance, grasp_frames
from collabot.grasping.options import AnnotationOptions
from collabot.robots.gripper import ROBOTIQ_2F85, GripperModel

SEED_RADIUS = 0.03  # [m] first contacts are seen points this close to p
LINE_RADIUS = 0.004  # [m] a partner lies this close to the closing line
NORMAL_RADIUS = 0.015  # [m] neighbourhood of the normal estimate
EDGE_RADIUS = 0.05  # [m] a rim within this distance of a first contact tells the slab's thickness


def crop_normals(points: np.ndarray, camera: np.ndarray) -> np.ndarray:
    """Unit normals (n, 3) of a crop, oriented toward the camera position ``camera`` (3,)."""
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(float)))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=NORMAL_RADIUS, max_nn=30))
    normals = np.asarray(cloud.normals)
    flip = np.einsum("ij,ij->i", normals, camera - points) < 0
    normals[flip] *= -1.0
    return normals


def analytic_local_grasp(points: np.ndarray, reference: np.ndarray, options: AnnotationOptions,
                         rng: np.random.Generator, gripper: GripperModel = ROBOTIQ_2F85) -> np.ndarray:
    """A (4, 4) gripper pose in the crop frame, or all-NaN when the crop admits no antipodal grasp.

    Args:
        points: (n, 3) crop in the camera frame centred on p (duplicates from resampling are fine).
        reference: (3,) p in the camera frame (the camera sits at −p in crop coordinates).
    """
    points = np.unique(points.astype(float), axis=0)
    pose = np.full((4, 4), np.nan)
    if len(points) < 10:
        return pose
    normals = crop_normals(points, -np.asarray(reference, dtype=float))
    tree = cKDTree(points)
    seeds = np.asarray(tree.query_ball_point(np.zeros(3), SEED_RADIUS), dtype=np.int64)
    seeds = seeds[np.argsort(np.linalg.norm(points[seeds], axis=1))]
    cos_limit = np.cos(np.arctan(options.friction))
    max_width = gripper.stroke - options.width_margin_m
    clearance = GripperClearance.from_points(points, options.collision_spacing_m, gripper, rng,
                                             face_slope=options.friction)
    for i in seeds:
        inward = -normals[i]
        rel = points - points[i]
        along = rel @ inward
        off_line = np.linalg.norm(rel - along[:, None] * inward, axis=1)
        partners = np.flatnonzero((along > options.min_width_m) & (along < max_width) & (off_line < LINE_RADIUS)
                                  & (normals @ inward >= cos_limit))  # partner's outward normal ≈ +inward
        if len(partners):
            far = points[partners[np.argmin(along[partners])]]
        else:
            thickness = _slab_thickness(points, normals, i, inward, max_width)
            if thickness is None:
                continue
            far = points[i] + thickness * inward  # the unseen opposite face of a slab, as the rim shows it
        contacts = np.array([[points[i], far]])
        y, free = clearance.free_angles(contacts, options.approach_angles)
        if not free.any():
            continue
        return grasp_frames(contacts, y, free)[0]
    return pose


def _slab_thickness(points: np.ndarray, normals: np.ndarray, seed: int, inward: np.ndarray,
                    max_width: float) -> float | None:
    """Thickness of the slab under a seen face, from the edge face beside it (normals ⟂ the face's).

    A single view of a board, a table top or a seat never shows its opposite face, but often shows
    its rim; the rim's extent along the inward normal is the slab's thickness (the first episode's
    table-top sampler makes the same inference). None when no rim is seen near the seed.
    """
    rel = points - points[seed]
    near = np.linalg.norm(rel, axis=1) < EDGE_RADIUS
    rim = near & (np.abs(normals @ inward) < 0.3)
    if rim.sum() < 5:
        return None
    depth = rel[rim] @ inward
    thickness = float(np.percentile(depth, 95) - max(0.0, float(np.percentile(depth, 5))))
    return thickness if 0.004 < thickness < max_width else None
