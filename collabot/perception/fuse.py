"""Fusion of masked views into the object cloud P_obj, and its quality against the true surface."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from collabot.perception.camera import CameraView, back_project, project
from collabot.perception.cloud import PointCloud


def fuse_views(views: Sequence[CameraView], masks: Sequence[np.ndarray], voxel: float = 0.01) -> PointCloud:
    """Back-project each mask, voxel-downsample, drop outliers, estimate normals facing that camera.

    Views are processed separately so each point keeps the view it came from (the grasp stage's
    single-view subsets P^i) and its normal is oriented towards the camera that saw it.
    """
    points, normals, ids = [], [], []
    for view, mask in zip(views, masks, strict=True):
        world = back_project(view.depth, mask, view.T_w_c, view.intrinsics)
        if len(world) < 10:
            continue
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(world)).voxel_down_sample(voxel)
        cloud, _ = cloud.remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)
        # grazing views spread pixel rows several voxels apart: the radius must span rows, or
        # neighbourhoods are collinear and the normals arbitrary
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=6 * voxel, max_nn=30))
        cloud.orient_normals_towards_camera_location(view.T_w_c[:3, 3])
        points.append(np.asarray(cloud.points))
        normals.append(np.asarray(cloud.normals))
        ids.append(np.full(len(cloud.points), view.view_id))
    if not points:
        return PointCloud(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), "cameras")
    merged = np.concatenate(points)
    # one point per voxel across all views: surfaces seen twice must not weigh twice
    _, first = np.unique(np.floor(merged / voxel).astype(np.int64), axis=0, return_index=True)
    first = np.sort(first)
    return PointCloud(merged[first], np.concatenate(normals)[first], np.concatenate(ids)[first].astype(float),
                      "cameras")


def visible_surface(surface: np.ndarray, views: Sequence[CameraView], tolerance: float = 0.01) -> np.ndarray:
    """Boolean mask of the (S, 3) surface samples that at least one view saw: inside its image and
    within ``tolerance`` [m] of the depth it rendered there (not hidden behind something)."""
    seen = np.zeros(len(surface), dtype=bool)
    for view in views:
        uv, z = project(surface, view.T_w_c, view.intrinsics)
        height, width = view.depth.shape
        u, v = np.floor(uv[:, 0]).astype(np.int64), np.floor(uv[:, 1]).astype(np.int64)
        inside = (z > 0) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
        rendered = np.zeros(len(surface))
        rendered[inside] = view.depth[v[inside], u[inside]]
        seen |= inside & (np.abs(rendered - z) < tolerance)
    return seen


def cloud_quality(cloud: PointCloud, surface: np.ndarray, within: float = 0.01,
                  visible: np.ndarray | None = None) -> dict[str, float]:
    """Accuracy and completeness of a cloud against (S, 3) samples of the true surface.

    Returns:
        ``accuracy_m``: mean distance cloud → surface; ``completeness_m``: mean distance
        surface → cloud; ``chamfer_m``: their mean; ``coverage``: fraction of the surface within
        ``within`` of the cloud (the unseen underside and far faces count as uncovered). With
        ``visible`` (a mask of the samples some camera saw) also ``completeness_visible_m``,
        ``chamfer_visible_m`` and ``coverage_visible``: the same against the seen surface only, what
        fusion can be asked to recover (the usual multi-view evaluation).
    """
    keys = ["accuracy_m", "completeness_m", "chamfer_m", "coverage"]
    if visible is not None:
        keys += ["completeness_visible_m", "chamfer_visible_m", "coverage_visible"]
    if len(cloud.points) == 0:
        return {key: 0.0 if key.startswith("coverage") else float("inf") for key in keys}
    to_surface, _ = cKDTree(surface).query(cloud.points)
    to_cloud, _ = cKDTree(cloud.points).query(surface)
    accuracy, completeness = float(to_surface.mean()), float(to_cloud.mean())
    quality = {"accuracy_m": accuracy, "completeness_m": completeness, "chamfer_m": 0.5 * (accuracy + completeness),
               "coverage": float(np.mean(to_cloud < within))}
    if visible is not None and visible.any():
        seen = float(to_cloud[visible].mean())
        quality.update(completeness_visible_m=seen, chamfer_visible_m=0.5 * (accuracy + seen),
                       coverage_visible=float(np.mean(to_cloud[visible] < within)))
    return quality
