"""Segmenters behind one interface: a mask of the named object in one RGB-D view.

- ``oracle``: the simulator's instance ids (an upper bound; every result row says when it ran).
- ``geometric``: no learned weights. Back-project the view, peel off the floor and walls by plane
  fitting, cluster the rest, and keep the cluster whose size and shape fit the category's prior.
- ``seem``: adapter slot for an open-vocabulary model whose checkpoint the user has locally.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

from collabot.errors import ConfigError
from collabot.perception.camera import CameraView, back_project

Segmenter = Callable[[CameraView, str], np.ndarray]


@dataclass(frozen=True)
class CategoryPrior:
    """Size prior of a category [m]: highest point and horizontal extent of the object."""

    top_height: tuple[float, float]
    extent: tuple[float, float]


PRIORS = {"table": CategoryPrior(top_height=(0.55, 0.9), extent=(0.6, 2.4))}


def oracle_segmenter(object_geoms: set[int]) -> Segmenter:
    """Mask = pixels whose simulator geom belongs to the object."""
    ids = np.array(sorted(object_geoms))

    def segment(view: CameraView, category: str) -> np.ndarray:
        return np.isin(view.geom_ids, ids)

    return segment


def geometric_segment(view: CameraView, category: str, stride: int = 1) -> np.ndarray:
    """Plane removal + DBSCAN clustering + category size prior; uses depth only (no simulator ids)."""
    if category not in PRIORS:
        raise ConfigError(f"no size prior for category {category!r}; known: {', '.join(sorted(PRIORS))}",
                          field="stages.perception.segmenter")
    prior = PRIORS[category]
    valid = view.depth > 0
    sparse = np.zeros_like(valid)
    sparse[::stride, ::stride] = True
    points = back_project(view.depth, valid & sparse, view.T_w_c, view.intrinsics)
    keep = _remove_structural_planes(points)
    rest = points[keep]
    if len(rest) == 0:
        return np.zeros_like(valid)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest)).voxel_down_sample(0.02)
    rest = np.asarray(cloud.points)
    # grazing views spread a surface's pixels far apart in depth: eps spans a few of them
    labels = np.asarray(cloud.cluster_dbscan(eps=0.08, min_points=8))
    best, best_size = -1, 0
    for label in range(labels.max() + 1):
        member = rest[labels == label]
        top = float(member[:, 2].max())
        extent = float(np.max(member[:, :2].max(axis=0) - member[:, :2].min(axis=0)))
        if prior.top_height[0] <= top <= prior.top_height[1] and prior.extent[0] <= extent <= prior.extent[1] \
                and len(member) > best_size:
            best, best_size = label, len(member)
    if best < 0:
        return np.zeros_like(valid)
    # pieces of the same surface and parts hanging below it (a table's legs, seen apart from its
    # top) belong to the object
    main = rest[labels == best]
    low, high = main[:, :2].min(axis=0) - 0.02, main[:, :2].max(axis=0) + 0.02
    members = labels == best
    for label in range(labels.max() + 1):
        part = rest[labels == label]
        if label != best and np.all(part[:, :2] >= low) and np.all(part[:, :2] <= high) \
                and part[:, 2].max() < main[:, 2].max() + 0.02:
            members |= labels == label
    chosen = cKDTree(rest[members])
    all_points = back_project(view.depth, valid, view.T_w_c, view.intrinsics)
    distance, _ = chosen.query(all_points, distance_upper_bound=0.03)
    mask = np.zeros_like(valid)
    v, u = np.nonzero(valid)
    mask[v[np.isfinite(distance)], u[np.isfinite(distance)]] = True
    return mask


def _remove_structural_planes(points: np.ndarray, max_planes: int = 5) -> np.ndarray:
    """Boolean mask of points not on the floor or a wall (large horizontal / vertical planes)."""
    keep = np.ones(len(points), dtype=bool)
    for _ in range(max_planes):
        idx = np.flatnonzero(keep)
        if len(idx) < 100:
            break
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[idx]))
        (a, b, c, d), inliers = cloud.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=200)
        normal = np.array([a, b, c]) / np.linalg.norm([a, b, c])
        inlier_points = points[idx[inliers]]
        spread = np.ptp(inlier_points, axis=0)
        floor = abs(normal[2]) > 0.95 and abs(d / c) < 0.03
        wall = abs(normal[2]) < 0.1 and spread[2] > 1.0
        if not (floor or wall) or len(inliers) < 0.1 * len(idx):
            break
        keep[idx[inliers]] = False
    return keep


def seem_segmenter(checkpoint: str) -> Segmenter:
    """Adapter for SEEM (open-vocabulary segmentation) from a local checkpoint.

    Raises:
        ConfigError: the checkpoint file is missing, or the SEEM package is not installed.
    """
    path = Path(checkpoint) if checkpoint else None
    if path is None or not path.is_file():
        raise ConfigError(f"SEEM checkpoint not found at {checkpoint!r}; download it and set its path",
                          field="stages.perception.seem_checkpoint")
    try:
        import seem  # type: ignore[import-not-found]  # noqa: F401
    except ImportError:
        raise ConfigError("the SEEM package is not installed in this environment; use segmenter: geometric",
                          field="stages.perception.segmenter") from None
    raise ConfigError("SEEM inference is not wired yet; use segmenter: geometric", field="stages.perception.segmenter")


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean masks (1 when both are empty)."""
    union = np.logical_or(a, b).sum()
    return 1.0 if union == 0 else float(np.logical_and(a, b).sum() / union)
