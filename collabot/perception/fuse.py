"""Fusion of masked views into the object cloud P_obj, and its quality against the true surface."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from collabot.perception.camera import CameraView, back_project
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


def cloud_quality(cloud: PointCloud, surface: np.ndarray, within: float = 0.01) -> dict[str, float]:
    """Accuracy and completeness of a cloud against (S, 3) samples of the true surface.

    Returns:
        ``accuracy_m``: mean distance cloud → surface; ``completeness_m``: mean distance
        surface → cloud; ``chamfer_m``: their mean; ``coverage``: fraction of the surface within
        ``within`` of the cloud (the unseen underside and far faces count as uncovered).
    """
    if len(cloud.points) == 0:
        return {"accuracy_m": float("inf"), "completeness_m": float("inf"), "chamfer_m": float("inf"),
                "coverage": 0.0}
    to_surface, _ = cKDTree(surface).query(cloud.points)
    to_cloud, _ = cKDTree(cloud.points).query(surface)
    accuracy, completeness = float(to_surface.mean()), float(to_cloud.mean())
    return {"accuracy_m": accuracy, "completeness_m": completeness, "chamfer_m": 0.5 * (accuracy + completeness),
            "coverage": float(np.mean(to_cloud < within))}
